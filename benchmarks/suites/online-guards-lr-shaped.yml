# Online guards pilot (issue #16), variant "lr-shaped": as online-guards-lr.yml for PF-GRPO, and A_prog
# centred on its group's mean, scaled to unit std within the group and clipped to [-3, 3] before it joins
# A_GRPO (lambda_prog 1). GRPO is unchanged by A_prog, so its "lr" run is the comparison.
description: >
  The smaller step plus a shaped A_prog (group baseline, unit std, clip 3) on PF-GRPO; else as
  online-guards-lr.
tasks: [pfrl_gym/MetaWorld-coffee-pull-v3, pfrl_gym/MetaWorld-hand-insert-v3]
seeds: [0]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0, progress_baseline: group, progress_scaling: std, progress_clip: 3.0}
