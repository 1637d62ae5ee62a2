# Issue #16: mw-ft-dev (benchmarks/suites/mw-ft-dev.yml: dial-turn, hammer, pick-out-of-hole, tasks nothing was
# tuned on) with PF-GRPO at 2.5x the zoo's online learning rate (5e-5 instead of 2e-5). With the stall stop an
# iteration's approx KL is 0.006-0.02 on mw-ft and the policy's entropy does not move over 46-91 iterations
# (benchmarks/mw-ft-stall), while several tasks sit at 0.8 for the last half of the budget; 2e-5 was chosen against
# 1e-4 (KL 2.6 on coffee-pull, benchmarks/online_guards.md) and nothing in between was tried. Its BC runs are
# mw-ft-dev's (same fingerprint; adopt them with --adopt-from). GRPO runs at the same 5e-5 as the control
# (session 20), so the comparison is of the two algorithms at one learning rate.
description: >
  mw-ft-dev's BC -> PF-GRPO and BC -> GRPO with learning_rate 5e-5 (zoo default 2e-5).
tasks:
  - pfrl_gym/MetaWorld-dial-turn-v3
  - pfrl_gym/MetaWorld-hammer-v3
  - pfrl_gym/MetaWorld-pick-out-of-hole-v3
seeds: [0, 1]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {learning_rate: 5.0e-5}
  bc_pf_grpo: {learning_rate: 5.0e-5}
