# Issue #16, session 31 (2026-12-24): mw-ft-held-relative-long-replay-k100 with the replay phase kept off the
# Gaussian head's log-std (PFGRPO success_replay_trains_log_std=False); all else equal, so that suite's seed-0
# runs are the comparison. Why: with the phase's NLL steps the log-std fell fast (policy entropy 2.76 -> 1.57 on
# basketball, 2.27 -> -0.25 on box-close) and pick-out-of-hole ended at 0.68 against PF-GRPO's 0.90 (3 seeds
# 0.91 +- 0.03). Fitting the mean to one's own samples shrinks their residual spread, so the NLL pulls the std
# down every iteration; this suite asks whether that collapse is what cost pick-out-of-hole (and box-close) and
# whether basketball's gain survives without it. bc_grpo is again the uniform-weight GRPO control.
description: >
  mw-ft-held-relative-long's BC -> PF-GRPO with a success-replay phase (100 steps per iteration at lr 3e-4, beta 1.5,
  w_max 20) that leaves the log-std to the surrogate, 640k env steps.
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
  bc_grpo: {success_replay_steps: 100, success_replay_learning_rate: 0.0003, success_replay_beta: null, success_replay_trains_log_std: false}
  bc_pf_grpo: {success_replay_steps: 100, success_replay_learning_rate: 0.0003, success_replay_beta: 1.5, success_replay_weight_max: 20.0, success_replay_trains_log_std: false}
