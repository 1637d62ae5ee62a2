# Issue #16: mw-ft-competent-episode's change (`progress_credit: episode`, every chunk of a rollout gets the
# rollout's mean A_prog) in mw-ft's own regime, BC starts at 20-80%: mw-ft-targets-none's eight tasks,
# protocol and BC starts (its BC runs are reused: same fingerprint), so that suite's GRPO and raw PF-GRPO runs
# are the comparison.
description: >
  mw-ft-targets-none's BC -> PF-GRPO with A_prog as each episode's mean per chunk (progress_credit: episode).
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
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}, progress_credit: episode}
