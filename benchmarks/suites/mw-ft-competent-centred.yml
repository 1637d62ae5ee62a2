# Issue #16, a cause check on mw-ft-competent: there PF-GRPO lost where its A_prog kept a negative mean over the
# whole run (handle-pull-side, run means -0.35 ... -0.63 per chunk; handle-press-side seed 2 from 0.00 to -0.56,
# as its success fell from 1.00 to 0.86) and won where that mean went to 0 (door-open, door-lock). A negative
# mean pushes every sampled chunk down: alone in the all-success groups of handle-press-side (A_GRPO is 0
# there), on top of A_GRPO in handle-pull-side's groups (mostly mixed: its sampled success is about 0.7). This
# reruns PF-GRPO on the two losing tasks with A_prog centred on its iteration mean (progress_baseline:
# iteration, no scaling), everything else as mw-ft-competent; its BC starts reproduce that suite's.
description: >
  mw-ft-competent's BC -> PF-GRPO on handle-pull-side and handle-press-side with A_prog minus its iteration mean.
tasks:
  - pfrl_gym/MetaWorld-handle-press-side-v3
  - pfrl_gym/MetaWorld-handle-pull-side-v3
seeds: [0, 1, 2]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
reach_level: 1.0
hyperparams:
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}, progress_baseline: iteration}
