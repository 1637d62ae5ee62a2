# Online guards pilot (issue #16), variant "paper": mw-ft's protocol (10 demos at noise 0.3, BC 3000 steps,
# 320k env steps, 6 curve points) on two of its tasks, seed 0, GRPO and PF-GRPO with the paper's update:
# no KL early stop, no dual clip, A_prog added raw (lambda_prog 1). benchmarks/bench_online_guards.py
# runs the three variants and writes benchmarks/online_guards.md.
description: >
  The paper's update (no step-size guard, raw A_prog) from the same BC start as mw-ft, on coffee-pull
  and hand-insert, seed 0: the baseline the guards are measured against.
tasks: [pfrl_gym/MetaWorld-coffee-pull-v3, pfrl_gym/MetaWorld-hand-insert-v3]
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
