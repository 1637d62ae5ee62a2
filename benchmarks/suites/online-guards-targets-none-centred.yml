# Online guards pilot (issue #16), variant "targets-none-centred": "targets-none" (the field's failure_targets:
# none) with A_prog centred on each group's mean (progress_baseline: group, no scaling). With failure_targets
# none, A_prog averages -0.7...-0.8 per chunk on mw-ft assembly (failures stall: about -1 a chunk), so every
# sampled chunk of an all-fail group is pushed down; centring leaves only the progress relative to the group.
# Tasks: assembly, where targets-none lost to GRPO on mw-ft (0.62 / 0.66 vs 0.86 / 0.78), and coffee-pull.
description: >
  PF-GRPO at the zoo step with the field's failure_targets: none and A_prog minus its group mean.
tasks: [pfrl_gym/MetaWorld-assembly-v3, pfrl_gym/MetaWorld-coffee-pull-v3]
seeds: [0]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}, progress_baseline: group}
