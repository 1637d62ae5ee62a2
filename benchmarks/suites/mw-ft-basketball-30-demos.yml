# Issue #16 probe of basketball's plateau (both arms stop near 0.6-0.7 on mw-ft-held-relative and its 640k run).
# The variation probe in benchmarks/mw-ft-held-relative/notes.md found the always-failed variations far from the 10
# demos' starts (hoop x beyond the demos' span on 4 of 7), and sampled actions rarely solve them, so GRPO groups there
# carry no signal. This asks whether coverage is the cause: the same suite on basketball alone with 30 demos instead
# of 10 (everything else as mw-ft-held-relative: noise 0.3, held 100 steps past success, relative positions, 3000 BC
# steps, 320k online env steps), seed 0 first (that suite's seed 0: BC 0.56, GRPO 0.62, PF-GRPO 0.64), then seed 1
# added after it (that suite's seed 1: BC 0.40, GRPO 0.56, PF-GRPO 0.62).
# A diagnostic of the cause, not a change of mw-ft's protocol.
description: >
  Basketball from 30 held + relative demos (mw-ft-held-relative has 10); BC, BC -> GRPO, BC -> PF-GRPO at 320k.
tasks:
  - pfrl_gym/MetaWorld-basketball-v3
seeds: [0, 1]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 30
demo_noise: 0.3
demo_steps_after_success: 100
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 320000
curve_points: 6
