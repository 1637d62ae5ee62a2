# Issue #16: the Progress Field ends stalled rollouts early (PF-GRPO's stall_patience), mw-ft's regime (BC starts at
# 20-80%). A failure runs to the 500-step time limit while a success ends at its success step, so failures take
# most of an iteration's env steps; benchmarks/probes/stall_truncation.md found that, from these BC starts, ending a
# rollout after 20 decision steps (100 env steps) without a new maximum of V toward the task prototype would save
# 45-53% of an iteration's env steps and end none of the successes early (assembly, basketball; 64 rollouts each).
# Same protocol, tasks and BC starts as mw-ft (its BC runs are reused: same fingerprint), whose BC -> GRPO and
# BC -> PF-GRPO runs (seeds 0-1) are the comparison. Arms: GRPO with the field trained only to stop rollouts
# (lambda_prog 0; the field as PF-GRPO's Meta-World entry builds it), and the zoo's PF-GRPO with the stop.
description: >
  mw-ft's BC -> GRPO and BC -> PF-GRPO with stalled rollouts ended by the Progress Field (stall_patience: 20).
tasks:
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-lever-pull-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
  - pfrl_gym/MetaWorld-peg-unplug-side-v3
seeds: [0, 1]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {stall_patience: 20, field_kwargs: {hidden_dim: 256, failure_targets: none}}
  bc_pf_grpo: {stall_patience: 20}
