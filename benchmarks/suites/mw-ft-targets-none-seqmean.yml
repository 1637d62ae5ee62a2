# Issue #16: the surrogate averaged per rollout first (loss_aggregation: episode, GRPO's sequence mean: every
# rollout counts once whatever its length) instead of per chunk. With per-chunk averaging a time-limited
# 500-step failure carries 3-10x the weight of a short success, so in a group of one success and seven
# failures the push down on the failures' sampled chunks outweighs the push up on the success (sampled success
# fell in every arm on basketball, GRPO included: 0.16 -> 0.06). Both GRPO and PF-GRPO (episode credit, group
# baseline: mw-ft-targets-none-episode-group) get it, from mw-ft-targets-none's BC starts (same fingerprint,
# so its BC runs are reused and its GRPO runs are the per-chunk comparison).
description: >
  mw-ft-targets-none's BC -> GRPO and -> PF-GRPO (episode credit, group baseline) with the surrogate averaged
  per rollout (loss_aggregation: episode).
tasks:
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-lever-pull-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
  - pfrl_gym/MetaWorld-peg-unplug-side-v3
seeds: [0, 1]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo:
    loss_aggregation: episode
  bc_pf_grpo:
    field_kwargs: {hidden_dim: 256, failure_targets: none}
    progress_credit: episode
    progress_baseline: group
    loss_aggregation: episode
