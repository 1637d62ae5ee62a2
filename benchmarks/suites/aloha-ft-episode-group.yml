# Issue #16, session 31 (2026-12-24): aloha-ft-episode plus a group baseline on A_prog (progress_baseline: group:
# each group's mean A_prog is subtracted). Why: on insertion seed 2 (BC 0.14) PF-GRPO fell to 0.02 (paper settings)
# and 0.00 (episode credit, no failure targets) while GRPO rose to 0.66; 81-94% of that run's groups failed entirely,
# so their update was A_prog alone, whose mean was -0.7 per chunk (std 1.1-2.0 per chunk with the paper's credit):
# a constant push down on the probability of every sampled chunk. A group baseline leaves an all-fail group only
# the ranking of its failures. GRPO does not read A_prog: aloha-ft's bc_grpo runs are the comparison.
description: >
  ALOHA transfer-cube and insertion from the aloha suite's 50-demo BC starts: BC -> GRPO vs BC -> PF-GRPO
  at 192k env steps, PF-GRPO with episode credit, a group baseline on A_prog and no failure targets.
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
  bc_pf_grpo: {progress_credit: episode, progress_baseline: group, field_kwargs: {hidden_dim: 256, failure_targets: none}}
