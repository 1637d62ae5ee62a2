# Does PF-RL separate from its baselines once BC leaves the floor? mw-dev's protocol on two of its
# tasks with 5x the demonstrations (50 at noise 0.3) and 2x the offline steps; everything else as mw-dev.
# pfrl-zoo benchmark --suite benchmarks/suites/mw-dev-50-demos.yml --jobs 2 --out benchmarks/mw-dev-50-demos
description: >
  mw-dev with 50 demonstrations per task instead of 10 (and 3000 offline steps instead of 1500), on
  assembly (where PF-GRPO beat GRPO at 10 demos) and peg-insert-side (where it tied): with 10 demos
  every arm sat at 0.00-0.19, so the comparisons said little.
tasks: [pfrl_gym/MetaWorld-assembly-v3, pfrl_gym/MetaWorld-peg-insert-side-v3]
seeds: [0, 1, 2]
arms: [bc, pf_awr, bc_grpo, bc_pf_grpo, pf_awr_pf_grpo]
demos: 50
demo_noise: 0.3
offline_steps: 3000
online_steps: 32000
curve_points: 2
