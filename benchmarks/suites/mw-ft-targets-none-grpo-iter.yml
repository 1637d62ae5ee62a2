# Issue #16, the control of mw-ft-targets-none-credit-oracle-iter / -credit-field-iter: plain GRPO (binary success,
# no failure credit) with advantage_normalization: iteration, so the iteration std's own effect on binary groups
# (a 1-of-8 group's success no longer gets +2.65 against a 4-of-8 group's +1) is measured apart from the graded
# credit's. Everything else is mw-ft-targets-none's GRPO; its BC starts are reused (same fingerprint).
description: >
  mw-ft's BC -> GRPO with advantages scaled by one std over the iteration's groups with a signal.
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
arms: [bc, bc_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {advantage_normalization: iteration}
