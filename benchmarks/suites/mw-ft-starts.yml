# Issue #16: a start curriculum for GRPO's groups. The plateau probe (benchmarks/mw-ft-groups/notes.md) found
# box-close and hand-insert stuck on a fixed set of variations, and 24-47% of mw-ft's groups ending uniform
# (A_GRPO = 0). The zoo's groups cycle through the 50 variations, so each gets the same share of rollouts,
# solved and hopeless ones alike. Here the groups' starts are drawn from the 50 variations by learnability
# p (1 - p) + 0.02, p the success rate of the variation's last group (start_sampling: learnability,
# pfrl_gym/algos/start_curriculum.py). Every mw-ft task, seed 0, both online arms from mw-ft's BC starts
# (same fingerprint: adopt them with --adopt-from); compare with mw-ft's seed-0 records (start_sampling: cycle).
description: >
  mw-ft's BC -> GRPO and BC -> PF-GRPO with group starts drawn by learnability (zoo: cycled).
tasks:
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-lever-pull-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
  - pfrl_gym/MetaWorld-peg-unplug-side-v3
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {start_sampling: learnability, start_pool: 50}
  bc_pf_grpo: {start_sampling: learnability, start_pool: 50}
