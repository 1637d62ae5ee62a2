# Issue #16, session 32 (2026-12-24): aloha-ft with A_prog only in mixed groups (progress_groups: mixed).
# Why: on aloha-ft's insertion, seed 2 (BC 0.14), PF-GRPO fell to 0.02 within a few iterations while GRPO from the
# same start rose to 0.66; the same fall came with a 4x smaller learning rate (aloha-ft-lr5e-6: 0.08, GRPO 0.06),
# with episode credit and no failure targets (aloha-ft-episode: 0.00) and with a group baseline on A_prog on top
# (aloha-ft-episode-group: 0.00 after 37k env steps, not finished). 81-94% of that run's groups failed entirely:
# GRPO takes no step from such a group, PF-GRPO steps on its A_prog alone. This suite keeps A_prog where a group
# holds a success and a failure and drops it from all-fail (and all-success) groups, so what separates it from
# GRPO is A_prog's credit inside the groups GRPO learns from. All else is aloha-ft (same BC starts, the paper's
# per-chunk credit and failure targets); aloha-ft's bc_grpo and bc_pf_grpo runs are the comparison.
description: >
  ALOHA transfer-cube and insertion from the aloha suite's 50-demo BC starts: BC -> GRPO vs BC -> PF-GRPO
  at 192k env steps, PF-GRPO with A_prog only in groups that hold both a success and a failure.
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
  bc_pf_grpo: {progress_groups: mixed}
