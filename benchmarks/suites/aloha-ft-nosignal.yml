# Issue #16, session 32 (2026-12-24): aloha-ft-mixed after the fix that an iteration without a learning signal takes
# no optimiser step (before it, Adam's momentum from the last iteration with a signal kept moving the policy: approx
# KL 0.24 and 0.78 in all-fail iterations of aloha-ft-mixed's insertion seed 2, which fell from 0.14 to 0.02).
# The fix changes GRPO wherever a whole iteration has no mixed group (insertion: 0-2 of its 23-29 iterations;
# transfer-cube: iterations where every group succeeds) and PF-GRPO with progress_groups: mixed; PF-GRPO with the
# paper's progress_groups: all always has a signal (A_prog), so aloha-ft's bc_pf_grpo runs stand as they are.
# Arms: GRPO and PF-GRPO (A_prog only in mixed groups), both with the fix; all else is aloha-ft.
description: >
  ALOHA transfer-cube and insertion from the aloha suite's 50-demo BC starts: BC -> GRPO vs BC -> PF-GRPO (A_prog
  only in mixed groups) at 192k env steps, iterations without a learning signal taking no optimiser step.
tasks:
  - pfrl_gym/AlohaInsertion-v0
  - pfrl_gym/AlohaTransferCube-v0
seeds: [0, 1, 2, 3, 4]  # 3 and 4 on insertion, GRPO only: the baseline of aloha-ft-mixed-episode's seeds 3 and 4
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
  bc_pf_grpo: {progress_groups: mixed}
