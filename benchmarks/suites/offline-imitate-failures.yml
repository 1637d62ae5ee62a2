# Why does PF-AWR trail BC on mw-dev? Arm pf_awr here also imitates the failed demonstrations,
# weighted by their A_prog towards the task prototype: BC's data with PF-AWR's weights.
# pfrl-zoo benchmark --suite benchmarks/suites/offline-imitate-failures.yml --out benchmarks/offline-why/imitate-failures
tasks: [pfrl_gym/MetaWorld-shelf-place-v3, pfrl_gym/MetaWorld-pick-place-wall-v3]
seeds: [0, 1, 2]
arms: [pf_awr]
demos: 10
demo_noise: 0.3
offline_steps: 1500
hyperparams:
  pf_awr: {imitate_failures: true}
