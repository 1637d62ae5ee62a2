# Issue #16, session 32 (2026-12-24): aloha-ft-tc-10-demos with target_kl 0.05 on both online arms (an iteration's
# epochs stop at the first minibatch whose approx KL to the rollout policy passes 1.5 x 0.05, SB3 PPO's rule).
# Why: from the 10-demo transfer-cube start both arms ran at a median approx KL of 2.5-3.3 per iteration with 85% of
# the ratios clipped (benchmarks/aloha-ft-tc-10-demos/notes.md). 0.05 is the guard's usual scale (ALOHA at 50 demos:
# 0.10-0.18 per iteration; Meta-World 0.01-0.04), chosen before running. Same BC starts.
description: >
  ALOHA transfer-cube from 10-demo BC starts: BC -> GRPO vs BC -> PF-GRPO at 192k env steps, target_kl 0.05.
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
hyperparams:
  bc_grpo: {target_kl: 0.05}
  bc_pf_grpo: {target_kl: 0.05}
