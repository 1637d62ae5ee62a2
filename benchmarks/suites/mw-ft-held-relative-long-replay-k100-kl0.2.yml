# Issue #16, session 31 (2026-12-24): mw-ft-held-relative-long-replay-k100 with the replay phase bounded by the
# policy change it makes (PFGRPO success_replay_target_kl 0.2: the phase ends once its approx KL from the policy the
# surrogate left, on the iteration's own decision steps, passes 0.2; checked every 10 steps). Why: logged on
# basketball's first 5 iterations (seed 0), the unbounded 100-step phase moved the policy by approx KL 2.6, 0.86,
# 0.58, 0.70, 0.52 per iteration, against the surrogate's 0.015-0.033: PF-GRPO + replay is then mostly online
# success imitation, and on pick-out-of-hole it ended like online PF-AWR (0.68-0.76, PF-GRPO 0.90). 0.2 lets the
# phase move the policy about 10x the surrogate's step, a quarter to a third of what it did unbounded.
# All else equal, so mw-ft-held-relative-long-replay-k100's seed-0 runs are the comparison.
description: >
  mw-ft-held-relative-long's BC -> PF-GRPO with a success-replay phase (100 steps per iteration at lr 3e-4, beta 1.5,
  w_max 20) bounded at approx KL 0.2 per iteration, 640k env steps.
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
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
demo_steps_after_success: 100
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 640000
curve_points: 8
hyperparams:
  bc_grpo: {success_replay_steps: 100, success_replay_learning_rate: 0.0003, success_replay_beta: null, success_replay_target_kl: 0.2}
  bc_pf_grpo: {success_replay_steps: 100, success_replay_learning_rate: 0.0003, success_replay_beta: 1.5, success_replay_weight_max: 20.0, success_replay_target_kl: 0.2}
