# Issue #16: mw-ft's protocol (10 demos at noise 0.3, 3000 BC steps, 320k online env steps, zoo defaults online)
# with the library's opt-in stronger Meta-World imitation data, both halves of it this time: demos recorded 100
# steps past their first success (the suite key demo_steps_after_success, which reaches the demo collection; the
# session-22/23 mw-ft-relative suite set it in an arm's hyperparams, where it was ignored) and relative-position
# observations. The 8 tasks are the selection measured with exactly these demos and observations
# (`python benchmarks/select_mw_ft.py --jobs 2 --hold 100 --relative`, benchmarks/mw-ft/selection_hold100_rel.md:
# the 8 of 16 qualifying tasks whose BC seed-0 success is closest to 0.5), chosen before any online run.
description: >
  mw-ft with demos held 100 steps past success and relative-position observations, on the tasks selected with
  them; BC, BC -> GRPO, BC -> PF-GRPO.
tasks:
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-pick-out-of-hole-v3
  - pfrl_gym/MetaWorld-pick-place-wall-v3
  - pfrl_gym/MetaWorld-push-v3
  - pfrl_gym/MetaWorld-shelf-place-v3
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
demo_steps_after_success: 100
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 320000
curve_points: 6
