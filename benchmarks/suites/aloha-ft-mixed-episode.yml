# Issue #16, session 32 (2026-12-24): aloha-ft-nosignal's PF-GRPO (A_prog only in mixed groups, no optimiser step
# without a signal) with every chunk of a rollout given that rollout's mean A_prog (progress_credit: episode).
# Why: with the per-chunk credit PF-GRPO-mixed ended insertion at 0.54 / 0.56 / 0.88 (seeds 2 / 0 / 1) against
# GRPO's 0.84 / 0.74 / 0.84 from the same starts. Inside a mixed group it differs from GRPO only by A_prog, whose
# per-chunk std (1.3-1.9) is larger than A_GRPO's (about 1), while its rollout mean ranks rollouts as success does
# (on Meta-World: benchmarks/probes/mixed_group_ranking.md). All else is aloha-ft-nosignal, whose GRPO runs (with
# the no-signal fix) are this suite's bc_grpo arm.
description: >
  ALOHA transfer-cube and insertion from the aloha suite's 50-demo BC starts: BC -> PF-GRPO at 192k env steps,
  A_prog only in mixed groups and per rollout (episode credit).
tasks:
  - pfrl_gym/AlohaInsertion-v0
  - pfrl_gym/AlohaTransferCube-v0
seeds: [0, 1, 2, 3, 4, 5, 6]  # 3-6 on insertion only (3 and 4 added when seeds 0-2 tied, 5 and 6 when 0-4 tied)
arms: [bc, bc_grpo, bc_pf_grpo]  # bc_grpo: aloha-ft-nosignal's GRPO runs (the same runs, adopted)
demos: 50
demo_noise:
  pfrl_gym/AlohaTransferCube-v0: 0.3
  pfrl_gym/AlohaInsertion-v0: 0.14
offline_steps: 3000
online_steps: 192000
eval_episodes: 50
curve_points: 6
hyperparams:
  bc_pf_grpo: {progress_groups: mixed, progress_credit: episode}
