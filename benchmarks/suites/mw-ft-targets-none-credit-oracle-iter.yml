# Issue #16, a cause check after mw-ft-targets-none-credit-oracle: graded failure rewards under GRPO's per-group
# std (eq. sim_advantage) give an all-fail group's failures, however little they differ, the same +-1 as a group
# split by success. advantage_normalization: iteration divides every group's centred rewards by one std over the
# iteration's groups with a signal, so an all-fail group weighs what its failures' spread is worth
# (pfrl_gym.algos.pf_grpo.grpo_advantages). Failures credited by the env's dense reward (an oracle ranking of failures):
# failure_credit 0.5, no per-chunk term (lambda_prog 0). Everything else is mw-ft-targets-none; its BC starts are
# reused (same fingerprint).
description: >
  mw-ft's BC -> GRPO with failed rollouts credited by the env's dense reward (an oracle ranking of failures), advantages scaled by the iteration's std.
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
  bc_pf_grpo: {lambda_prog: 0.0, failure_credit: 0.5, progress_source: dense, train_field: false, advantage_normalization: iteration}
