# mw-ft (zoo_configs/benchmarks.yml) with the field trained with failure_targets: none (issue #16): failed
# rollouts train the Progress Field only as contrastive negatives, not toward their own terminal. The
# online-guards pilot (benchmarks/online-guards/targets-none) was the first PF-GRPO variant at or above GRPO
# on its two tasks; this runs the controlled pair (BC -> GRPO, BC -> PF-GRPO) on all eight mw-ft tasks,
# seeds 0 and 1. GRPO is rerun here rather than read from mw-ft's records: the BC starts retrained on this
# machine differ from those (assembly seed 0: 0.58 here, 0.64 there), so only a pair run side by side
# shares its start.
description: >
  mw-ft's BC -> GRPO and BC -> PF-GRPO, PF-GRPO with the field's failure_targets: none (failures are contrastive negatives only).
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
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}}
