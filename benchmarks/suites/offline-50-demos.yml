# Why does PF-AWR trail BC on mw-dev? With 10 demonstrations both arms sit near 0 success; with 50 (same
# noise 0.3) BC leaves the floor, and the comparison says whether the A_prog weights help when imitation works.
# pfrl-zoo benchmark --suite benchmarks/suites/offline-50-demos.yml --out benchmarks/offline-why/50-demos
tasks: [pfrl_gym/MetaWorld-pick-place-wall-v3]
seeds: [0, 1, 2]
arms: [bc, pf_awr]
demos: 50
demo_noise: 0.3
offline_steps: 1500
