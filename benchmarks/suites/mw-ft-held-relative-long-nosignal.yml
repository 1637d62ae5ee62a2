# Issue #16, session 32 (2026-12-24): mw-ft-held-relative-long's GRPO arm, seed 0, rerun after the no-signal fix
# (pfrl_gym/algos/pf_grpo/pf_grpo.py, PFGRPO._has_learning_signal). Before it, an iteration in which every group
# was uniform (all 8 rollouts succeeded or all failed) gave GRPO all-zero advantages, yet its 32 optimiser steps
# still moved the policy by Adam's momentum from the iteration before. PF-GRPO with A_prog in every group always
# has a signal, so its runs there stand; GRPO's may not. This suite says how much of PF-GRPO's seed-0 lead on that
# suite (0.890 vs 0.818) the drift made. All else is mw-ft-held-relative-long (its BC starts reproduce exactly).
# Session 34 (2026-12-24): seeds 1 and 2 added, so that the suite's 3-seed GRPO figures all follow the fix.
description: >
  mw-ft-held-relative-long's BC -> GRPO arm, 3 seeds, after the fix that an iteration without a learning signal
  takes no optimiser step.
tasks:
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-pick-out-of-hole-v3
  - pfrl_gym/MetaWorld-pick-place-wall-v3
  - pfrl_gym/MetaWorld-push-v3
  - pfrl_gym/MetaWorld-shelf-place-v3
seeds: [0, 1, 2]
arms: [bc, bc_grpo]
demos: 10
demo_noise: 0.3
demo_steps_after_success: 100
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 640000
curve_points: 8
hyperparams:
  pf_awr_online: {gradient_steps_per_iteration: 50}
