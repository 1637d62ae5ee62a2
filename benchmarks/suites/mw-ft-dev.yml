# Issue #16: mw-ft's protocol on the three tasks that qualified for mw-ft (BC start in [0.2, 0.8],
# benchmarks/mw-ft/selection.md) but were not among its 8: dial-turn (BC 0.74), hammer (0.76) and pick-out-of-hole
# (0.76). Nothing was tuned on them, so they check the zoo's PF-GRPO defaults chosen on mw-ft (the field's stall
# stop, stall_patience: 20) on tasks the choice never saw, and are where further defaults (the online learning
# rate: benchmarks/suites/mw-ft-dev-lr.yml) are tried before mw-ft measures them. coffee-push, disassemble,
# stick-pull and bin-picking stay out (kept for independent checks).
description: >
  mw-ft's protocol (BC starts from 10 demos at noise 0.3, 320k online env steps) on the three qualifying
  Meta-World tasks mw-ft left out: a development set for the online defaults.
tasks:
  - pfrl_gym/MetaWorld-dial-turn-v3
  - pfrl_gym/MetaWorld-hammer-v3
  - pfrl_gym/MetaWorld-pick-out-of-hole-v3
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
