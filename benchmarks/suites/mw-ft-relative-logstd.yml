# Issue #16: can the online update sharpen its own exploration? At the zoo's online learning rate (2e-5) and about
# 1,200-2,400 Adam updates a run the Gaussian log-std moves by at most about 0.02-0.05, so every mw-ft run samples at
# the spread BC calibrated, and sampled success stays below the deterministic one (mw-ft-relative seed 0: rollouts
# 0.14-0.91 against deterministic 0.28-1.00 at the end). This suite is mw-ft-relative's seed 0 with PF-GRPO's
# log-std given a rate of its own (log_std_learning_rate 3e-4, the rate SB3's PPO gives its log-std by default),
# everything else unchanged; compare with mw-ft-relative's seed-0 PF-GRPO records from the same BC starts.
# Not run yet (prepared in session 24; about 40 min here). Adopt the BC starts, then run the 8 PF-GRPO runs:
#   pfrl-zoo benchmark --suite benchmarks/suites/mw-ft-relative-logstd.yml --out benchmarks/mw-ft-relative-logstd \
#     --arms bc --adopt-from benchmarks/suites/mw-ft-relative.yml benchmarks/mw-ft-relative
#   pfrl-zoo benchmark --suite benchmarks/suites/mw-ft-relative-logstd.yml --out benchmarks/mw-ft-relative-logstd --jobs 2
# (the adopted records point at mw-ft-relative's BC models; on a fresh clone those are retrained first).
description: >
  mw-ft-relative, seed 0, PF-GRPO with log_std_learning_rate 3e-4.
tasks:
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-lever-pull-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
  - pfrl_gym/MetaWorld-peg-unplug-side-v3
seeds: [0]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {log_std_learning_rate: 0.0003}
