# Issue #16, session 31 (2026-12-24): aloha-ft with the online learning rate at 5e-6 instead of the zoo configs' 2e-5.
# Why: on aloha-ft's insertion, seed 0, both online arms ran at approx KL 0.13-0.38 per iteration with a clip fraction
# of 0.53-0.63 (Meta-World at 2e-5: 0.01-0.03 and 0.1-0.2), i.e. most of each update clipped. ALOHA rolls out at
# temperature 0.25, so its log-probabilities are 16x as sensitive to a move of the mean as at temperature 1; KL
# grows about with the square of the step, so 2e-5 * sqrt(0.02 / 0.2) ~ 6e-6 would put ALOHA near Meta-World's
# per-iteration KL. Chosen from those diagnostics, not from success. All else is aloha-ft (same BC starts).
description: >
  ALOHA transfer-cube and insertion from the aloha suite's 50-demo BC starts: BC -> GRPO vs BC -> PF-GRPO
  at 192k env steps, online learning rate 5e-6.
tasks:
  - pfrl_gym/AlohaInsertion-v0
  - pfrl_gym/AlohaTransferCube-v0
seeds: [0, 1, 2]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 50
demo_noise:
  pfrl_gym/AlohaTransferCube-v0: 0.3
  pfrl_gym/AlohaInsertion-v0: 0.14
offline_steps: 3000
online_steps: 192000
eval_episodes: 50
curve_points: 6
hyperparams:
  bc_grpo: {learning_rate: 0.000005}
  bc_pf_grpo: {learning_rate: 0.000005}
