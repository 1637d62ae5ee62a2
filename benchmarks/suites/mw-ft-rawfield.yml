# Issue #15/#16 (session 20): mw-ft's PF-AWR and PF-AWR -> PF-GRPO with the field on the flat states
# (features: raw) instead of the policy trunk. On 14 imitation datasets the raw-state field scored 0.57 against the
# trunk field's 0.54 (benchmarks/imitation/notes.md); a PF-GRPO run started from PF-AWR inherits the field's
# features, and every online default was measured with trunk fields, so this is the online check before any
# default changes. Compare with benchmarks/mw-ft (same protocol, seed 0: PF-AWR 0.47, PF-AWR -> PF-GRPO 0.69).
description: >
  mw-ft's PF-AWR (features raw) and PF-AWR -> PF-GRPO from it, seed 0.
tasks:
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-lever-pull-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
  - pfrl_gym/MetaWorld-peg-unplug-side-v3
seeds: [0]
arms: [pf_awr, pf_awr_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  pf_awr: {features: raw}
