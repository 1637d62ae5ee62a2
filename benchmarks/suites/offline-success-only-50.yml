# Is PF-AWR's lead over BC at 50 demos (mw-dev-50-demos) its A_prog weights, or leaving the failed
# demos out of the imitation? Arm pf_awr here is PF-AWR with every weight 1 (beta -> infinity): behaviour
# cloning of the successful demonstrations only, on mw-dev-50-demos' data and budget.
# pfrl-zoo benchmark --suite benchmarks/suites/offline-success-only-50.yml --jobs 2 --out benchmarks/offline-why/success-only-50
tasks: [pfrl_gym/MetaWorld-assembly-v3, pfrl_gym/MetaWorld-peg-insert-side-v3]
seeds: [0, 1, 2]
arms: [pf_awr]
demos: 50
demo_noise: 0.3
offline_steps: 3000
hyperparams:
  pf_awr: {beta: 1.0e+9}
