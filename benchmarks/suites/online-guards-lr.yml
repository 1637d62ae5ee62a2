# Online guards pilot (issue #16), variant "lr": as online-guards-paper.yml, with a smaller step on
# both arms: learning rate 2e-5 (the zoo default is 1e-4) and dual clip 3, every epoch run. A_prog raw.
description: >
  A smaller step (learning_rate 2e-5, dual_clip 3, all 4 epochs) on GRPO and PF-GRPO, A_prog raw; else
  as online-guards-paper.
tasks: [pfrl_gym/MetaWorld-coffee-pull-v3, pfrl_gym/MetaWorld-hand-insert-v3]
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0}
  bc_pf_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0}
