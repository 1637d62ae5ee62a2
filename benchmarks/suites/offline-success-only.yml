# Why does PF-AWR trail BC on mw-dev? Arm pf_awr here is PF-AWR with every weight 1 (beta -> infinity):
# behaviour cloning of the successful demonstrations only, PF-AWR's data without its A_prog weights.
# pfrl-zoo benchmark --suite benchmarks/suites/offline-success-only.yml --out benchmarks/offline-why/success-only
tasks: [pfrl_gym/MetaWorld-shelf-place-v3, pfrl_gym/MetaWorld-pick-place-wall-v3]
seeds: [0, 1, 2]
arms: [pf_awr]
demos: 10
demo_noise: 0.3
offline_steps: 1500
hyperparams:
  pf_awr: {beta: 1.0e+9}
