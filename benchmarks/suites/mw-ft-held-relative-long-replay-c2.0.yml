# Issue #16, session 30 (2026-12-24): PF-GRPO with success replay (PFGRPO success_replay_coef, pfrl_gym/algos/pf_grpo/
# success_replay.py), coefficient 2.0, weights min(exp(A_prog / 1.5), 20) as online PF-AWR's on Meta-World. Everything
# else is mw-ft-held-relative-long (the same demos, BC starts, budget and evaluation), so its BC -> GRPO and
# BC -> PF-GRPO runs are the comparison. Pilot: basketball seed 0 first, the task where GRPO and PF-GRPO plateau at
# 0.66 and online PF-AWR (which imitates its successes) reaches 0.88; the coefficient is chosen there (so basketball
# is a tuning task) and then run on the other 7 tasks, which nothing was tuned on.
description: >
  mw-ft-held-relative-long's BC -> PF-GRPO with success replay (coefficient 2.0, beta 1.5, w_max 20), 640k env steps.
tasks:
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-pick-out-of-hole-v3
  - pfrl_gym/MetaWorld-pick-place-wall-v3
  - pfrl_gym/MetaWorld-push-v3
  - pfrl_gym/MetaWorld-shelf-place-v3
seeds: [0, 1, 2]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
demo_steps_after_success: 100
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 640000
curve_points: 8
hyperparams:
  bc_pf_grpo: {success_replay_coef: 2.0, success_replay_beta: 1.5, success_replay_weight_max: 20.0}
