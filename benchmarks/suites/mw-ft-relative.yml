# Issue #16: is mw-ft's plateau the SFT start's coverage? The probes (benchmarks/mw-ft-groups/plateau_geometry.md)
# find the variations that fine-tuned runs never solve lying beyond the demos' span in object x (hand-insert: 88%
# of them against 12% of the solved ones), and a start curriculum that halves the all-fail groups
# (benchmarks/mw-ft-starts) does not move them. This suite keeps mw-ft's protocol (10 demos at noise 0.3, 3000 BC
# steps, 320k online env steps, zoo defaults online) and changes only the imitation data and observations, to the
# library's opt-in stronger Meta-World imitation (benchmarks/imitation.md: mw-dev BC 0.34 -> 0.49): demos that go
# on 100 steps past their success, and observations with goal - hand, object - hand and goal - object appended
# (relative_positions), which put a far placement's later phases (object in hand, near the goal) inside the
# demos' span. Seed 0, every mw-ft task; compare with mw-ft's seed-0 records.
# Seeds 1 and 2 were added with `--seeds 3` (session 23): 3-seed results in benchmarks/mw-ft-relative/notes.md.
# CORRECTION (session 24): the demos of every run here were NOT held past success. The file set
# `hyperparams: bc: {demo_steps_after_success: 100}`, but a suite collects its demos itself (once per task, for
# every arm) and that key only applies when `pfrl-zoo train` collects its own, so it was ignored (the demos end at
# their success: basketball's 9 successes are 83-125 steps long). What this suite measured is relative-position
# observations alone. The key was removed (suites now refuse demo keys in an arm's hyperparams, and hold demos with
# the suite key demo_steps_after_success); the records were restamped with the fingerprint of this file, which
# describes the same runs (benchmarks/mw-ft-relative/notes.md).
description: >
  mw-ft with relative-position observations (demos not held past success); BC, BC -> GRPO, BC -> PF-GRPO.
tasks:
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-lever-pull-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
  - pfrl_gym/MetaWorld-peg-unplug-side-v3
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 320000
curve_points: 6
