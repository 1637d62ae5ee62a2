# Issue #16, session 31 (2026-12-24): aloha-ft with Meta-World's PF-GRPO advantage settings on ALOHA too:
# progress_credit episode (each rollout's mean A_prog on all its chunks) and failure_targets none (failed rollouts
# train the field only as contrastive negatives). ALOHA's zoo entry keeps the paper's per-chunk credit and terminal
# failure targets, which on Meta-World lost to GRPO (benchmarks/mw-ft-targets-none/notes.md,
# benchmarks/mw-ft-targets-none-episode/notes.md). Why here: on aloha-ft's insertion, seed 0, PF-GRPO ended 0.50
# against GRPO's 0.70 from the same 0.18 start, with the field's VOC on failed rollouts 0.56-0.66 (1.00 on
# successes). GRPO does not read A_prog, so aloha-ft's bc_grpo runs are this suite's comparison.
description: >
  ALOHA transfer-cube and insertion from the aloha suite's 50-demo BC starts: BC -> GRPO vs BC -> PF-GRPO
  at 192k env steps, PF-GRPO with episode credit and no failure targets.
tasks:
  - pfrl_gym/AlohaInsertion-v0
  - pfrl_gym/AlohaTransferCube-v0
seeds: [0, 1, 2]
arms: [bc, bc_pf_grpo]
demos: 50
demo_noise:
  pfrl_gym/AlohaTransferCube-v0: 0.3
  pfrl_gym/AlohaInsertion-v0: 0.14
offline_steps: 3000
online_steps: 192000
eval_episodes: 50
curve_points: 6
hyperparams:
  bc_pf_grpo: {progress_credit: episode, field_kwargs: {hidden_dim: 256, failure_targets: none}}
