# Issue #16's MT10 goal (every online arm at or above its BC start; PF-GRPO >= BC + 0.15) in the paper's regime:
# the mt10 suite gives its online arms 120k env steps, three iterations of MT10's 10 groups, which measures
# nothing but the first steps. Here the online arms get 640k env steps (the budget of mw-ft-held-relative-long,
# where PF-GRPO led GRPO on Meta-World) and 5 evaluations of the 500 starts, from BC starts trained on the
# demonstrations that gave MT10's best BC (benchmarks/imitation.md, group mt10hold: held 100 steps past success,
# relative-position observations; BC 0.83). GRPO and PF-GRPO use their zoo configs (MT10's entries; PF-GRPO's
# inherits the Meta-World settings: episode credit, failure_targets none, stall_patience 20). Chosen before running.
description: >
  MT10 as one multi-task policy, from BC on 100 demos held 100 steps past success with relative positions,
  online arms at 640k env steps (at least 16 iterations of 10 groups x 8, more when rollouts end early), 5 evaluation points; 3 seeds.
tasks: [pfrl_gym/MetaWorld-MT10-v3]
seeds: [0, 1, 2]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 100
demo_noise: 0.3
demo_steps_after_success: 100
env_kwargs: {relative_positions: true}
offline_steps: 10000
online_steps: 640000
curve_points: 5
