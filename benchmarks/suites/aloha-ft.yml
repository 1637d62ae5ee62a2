# Issue #16, session 31 (2026-12-24): the ALOHA goal of #16 ("PF-GRPO raises both tasks above their SFT
# start by >= 0.2, after the SFT issue lifts them"), never measured since #15 lifted BC to 0.88 (transfer-cube)
# and 0.29 (insertion) at 50 demos (benchmarks/imitation.md). The `aloha` suite's online budget (3 iterations)
# predates that; this one is the aloha suite's demos and offline stage with an online budget in mw-ft's
# regime: 20 iterations of 32 rollouts (up to 300 steps each), six evaluations on 50 seeded episodes.
# Everything else is the zoo configs (pf_grpo / grpo: rollout temperature 0.25 on ALOHA,
# benchmarks/rollout_temperature_aloha.md; PF-GRPO keeps the paper's per-chunk credit and failure targets).
# Its committed results were made so; since 2026-12-24 ALOHA's PF-GRPO zoo entry gives A_prog only to mixed groups and
# per rollout, and GRPO takes no step without a signal, so a rerun runs those (benchmarks/aloha-ft/notes.md).
description: >
  ALOHA transfer-cube and insertion from the aloha suite's 50-demo BC starts: BC -> GRPO vs BC -> PF-GRPO
  at 192k env steps (20 iterations of 32 rollouts when every rollout runs its 300 steps).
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
