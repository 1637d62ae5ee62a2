# Online guards pilot (issue #16), variant "step": as online-guards-paper.yml, with step-size guards on
# both arms: SB3-PPO KL early stop (target_kl 0.02) and dual clip 3 for negative advantages. A_prog raw.
description: >
  Step-size guards (target_kl 0.02, dual_clip 3) on GRPO and PF-GRPO, A_prog as the paper adds it; else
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
  bc_grpo: {target_kl: 0.02, dual_clip: 3.0}
  bc_pf_grpo: {target_kl: 0.02, dual_clip: 3.0}
