# Issue #16: a pilot of the group count. Every iteration of the zoo's PF-GRPO and GRPO rolls out n_groups = 4
# groups of 8 (4 variations of the task per update); the paper's simulation runs use 64 groups of 8
# (pf-rl.tex, app. sim_details). On mw-ft several curves flatten at 0.72-0.86 over the second half of the budget
# while the training rollouts' success swings between iterations (box-close seed 0: 0.97 in the last iteration,
# 0.65 on the mean), which is what a gradient taken over 4 starts would give. This suite doubles the groups
# (n_groups 8: half the iterations for the same env steps) on three of mw-ft's tasks whose curves flatten,
# seed 0, for both algorithms; its BC runs are mw-ft's (same fingerprint; adopt them with --adopt-from).
# A pilot on mw-ft's own tasks: a lever it finds is measured on the whole of mw-ft (and mw-ft-dev) before it
# becomes a default.
description: >
  mw-ft's BC -> GRPO and BC -> PF-GRPO on box-close, coffee-pull and hand-insert with n_groups 8 (zoo: 4).
tasks:
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {n_groups: 8}
  bc_pf_grpo: {n_groups: 8}
