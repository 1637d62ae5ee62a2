# Issue #16, session 32 (2026-12-24): transfer-cube from a BC start below the ceiling. With 50 demos its BC ends at
# 0.98-1.00 (aloha-ft), so #16's "+0.2 over the SFT start" cannot be measured there; here the same protocol starts
# from 10 demos (noise 0.3). The demo count was picked before running; BC ran first to see where it starts.
# Zoo configs as of 2026-12-24 (ALOHA PF-GRPO: A_prog in mixed groups, per rollout; GRPO with the no-signal fix).
description: >
  ALOHA transfer-cube from 10-demo BC starts: BC -> GRPO vs BC -> PF-GRPO at 192k env steps.
tasks:
  - pfrl_gym/AlohaTransferCube-v0
seeds: [0, 1, 2]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 192000
eval_episodes: 50
curve_points: 6
