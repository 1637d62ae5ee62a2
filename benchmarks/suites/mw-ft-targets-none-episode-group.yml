# Issue #16: mw-ft-targets-none-episode (A_prog as each rollout's mean, progress_credit: episode) plus a group
# baseline (progress_baseline: group): each rollout's A_prog minus its group's chunk mean, so an all-fail group
# (A_GRPO = 0) keeps only which failure got further instead of a near-uniform push down on every sampled chunk
# (basketball seed 1 fell 0.18 -> 0.08 with 75-90% all-fail groups). mw-ft-targets-none's tasks, protocol and
# BC starts (its BC runs are reused: same fingerprint), so that suite's GRPO runs are the comparison.
description: >
  mw-ft-targets-none's BC -> PF-GRPO with episode-mean A_prog minus its group's mean (progress_credit: episode,
  progress_baseline: group).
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
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo:
    field_kwargs: {hidden_dim: 256, failure_targets: none}
    progress_credit: episode
    progress_baseline: group
