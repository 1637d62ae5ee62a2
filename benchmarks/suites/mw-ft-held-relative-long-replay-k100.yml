# Issue #16, session 30 (2026-12-24): PF-GRPO with a success-replay phase (PFGRPO success_replay_steps,
# pfrl_gym/algos/pf_grpo/success_replay.py): after each iteration's surrogate epochs, 100 Adam steps at lr 3e-4 (online
# PF-AWR's Meta-World rate) on 256 replayed successful chunks, weighted min(exp(A_prog / 1.5), 20). Everything else
# is mw-ft-held-relative-long (the same demos, BC starts, budget and evaluation), so its BC -> GRPO and
# BC -> PF-GRPO runs are the comparison. The in-loss replay term (success_replay_coef 0.5 and 2.0, suites
# mw-ft-held-relative-long-replay-c*) left basketball at PF-GRPO's level at 322k and its replay loss hardly moved at
# the surrogate's lr 2e-5, hence this phase. Basketball seed 0 first (GRPO and PF-GRPO plateau at 0.66 there,
# online PF-AWR reaches 0.88): the step count is chosen on it (a tuning task), then run on the other 7 tasks.
# 100 steps was chosen at about 250k env steps of the basketball pilots (100 steps 0.76 at 242k, 50 steps 0.68 at
# 243k; PF-GRPO 0.62, GRPO 0.56): it is also about online PF-AWR's imitation per env step (50 steps per iteration of
# 8 episodes, about 2,200 env steps, against PF-GRPO's iterations of 32 episodes, about 5,300 env steps).
# bc_grpo here is the control: plain GRPO with the same phase, uniform weights (it has no A_prog), asking whether
# the gain is the replay's or the field's.
description: >
  mw-ft-held-relative-long's BC -> PF-GRPO with a success-replay phase (100 steps per iteration at lr 3e-4, beta 1.5,
  w_max 20), 640k env steps.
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
  bc_grpo: {success_replay_steps: 100, success_replay_learning_rate: 0.0003, success_replay_beta: null}
  bc_pf_grpo: {success_replay_steps: 100, success_replay_learning_rate: 0.0003, success_replay_beta: 1.5, success_replay_weight_max: 20.0}
