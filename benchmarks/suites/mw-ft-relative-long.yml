# Issue #16: does PF-GRPO keep climbing past mw-ft's 320k env steps while GRPO stays flat? Over mw-ft-relative's
# 3 seeds the mean PF-GRPO curve still rose over its last evaluation (0.723 -> 0.744) while GRPO's had flattened
# (0.669 -> 0.668). This suite is mw-ft-relative with twice the online budget (640k env steps, 8 curve points)
# on its five tasks that no arm finishes (box-close, coffee-pull, assembly, basketball, peg-insert-side; the other
# three end at 0.94-1.00 under both arms). Seed 1 first, chosen before running: its 320k gap (+0.037) is the smallest
# of the three, so the longer budget is not tried on the seed most favourable to PF-GRPO; seed 2 (+0.070) was added
# after seed 1's result, as its replication. Seed 0 (+0.123) is not run.
# CORRECTION (session 24): as in mw-ft-relative.yml, the demos are not held past success (the arm key that was
# meant to hold them was ignored by the suite's own demo collection and has been removed; records restamped).
description: >
  mw-ft-relative at 640k online env steps on its five unfinished tasks; BC, BC -> GRPO, BC -> PF-GRPO.
tasks:
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-coffee-pull-v3
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-peg-insert-side-v3
seeds: [1, 2]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 640000
curve_points: 8
