# mw-ft-targets-none with A_prog centred and scaled to unit std over each iteration (issue #16). In the
# mw-ft-targets-none runs the per-chunk std of A_prog grew over training (assembly seed 0: 0.67 -> 1.8,
# lever-pull seed 1: 1.0 -> 2.3, peg-unplug-side seed 1: 2.2 -> 1.3 after a peak of 2.8) while A_GRPO's
# stays near 1, and its mean sits at -0.6 ... -0.9; PF-GRPO's curves peak early and then fall back. This
# suite asks whether a constant weight of A_prog (its share of the update no longer growing, no constant
# negative offset) keeps PF-GRPO climbing with GRPO. Only BC and PF-GRPO run: BC reproduces bit for bit on
# one machine, so where the BC start equals mw-ft-targets-none's, that suite's GRPO run is the comparison.
description: >
  mw-ft-targets-none's BC -> PF-GRPO with A_prog centred and scaled to unit std over each iteration
  (progress_baseline iteration, progress_scaling std).
tasks:  # the three tasks where PF-GRPO lost most first
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-peg-unplug-side-v3
  - pfrl_gym/MetaWorld-lever-pull-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
seeds: [0]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo:
    field_kwargs: {hidden_dim: 256, failure_targets: none}
    progress_baseline: iteration
    progress_scaling: std
