# Issue #16, an upper-reference check: would ranking failed rollouts well give PF-GRPO an edge over GRPO here?
# The field ranks a group's failures weakly (progress/failure_ranking_corr with the final dense reward
# -0.4 .. 0.4), so every way of turning its ranking into credit (graded failure rewards, episode credit with
# a group baseline) tied or lost to GRPO. This arm gives failures the credit a perfect ranker would:
# failure_credit 0.5 times the share of the iteration's best dense-reward level the rollout reached
# (progress_source: dense, pfrl_gym.algos.pf_grpo.dense_levels; privileged, not the method), no per-chunk
# term (lambda_prog 0), no field trained. Everything else is mw-ft-targets-none; its BC starts are reused.
description: >
  mw-ft's BC -> GRPO with failed rollouts credited by the env's dense reward (an oracle ranking of failures).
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
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {lambda_prog: 0.0, failure_credit: 0.5, progress_source: dense, train_field: false}
