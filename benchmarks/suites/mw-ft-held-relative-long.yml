# Issue #16: mw-ft-held-relative (demos held 100 steps past success, relative-position observations, the 8 tasks
# selected with exactly these data) at twice the online budget, 640k env steps and 8 curve points. On
# mw-ft-relative-long the doubled budget grew PF-GRPO's lead over GRPO from +0.03 to +0.12 (seed 1) on the tasks
# neither arm finished; this asks whether the same holds from the held + relative starts, where both arms already
# climb higher at 320k. All 8 tasks are run so the suite's mean is the #16 figure. Seed 0 first, chosen before
# running: its 320k gap (+0.045) is the smallest of the three seeds, so the longer budget is not tried on the seed
# most favourable to PF-GRPO. Seed 1 (added after seed 0's result) was run on the 5 tasks neither arm brought to
# 0.95 on seed 0 (assembly, basketball, pick-out-of-hole, pick-place-wall, shelf-place), for lack of time; its
# box-close, hand-insert and push runs were added next session, together with seed 2 on all 8 tasks (seed 1's
# three remaining tasks first, then seed 2), so the suite's mean covers 3 seeds.
# The other arms #16 asks of mw-ft (PF-AWR -> PF-GRPO, the paper's protocol; PPO on the dense reward; online
# PF-AWR) were added on 2026-12-22 and run on seed 0 (PF-AWR -> PF-GRPO, then online PF-AWR, then PPO: PPO from scratch
# scored 0.00 on all 8 mw-ft tasks at 320k, 3 seeds), one seed because three would take about 9 h here.
# Online PF-AWR at the zoo's 200 gradient steps per iteration took about 80 min per 480k env steps (2026-12-22,
# runs stopped, curves in pf_awr_online_partial_seed0.json); on 2026-12-24 the arm was set to 50 steps per
# iteration (about 2.5x less wall time per run, the same 640k env steps) and run on assembly and basketball first,
# the two tasks with 200-step curves, before the other six.
description: >
  mw-ft-held-relative at 640k online env steps on its 8 tasks; BC, BC -> GRPO, BC -> PF-GRPO (3 seeds);
  PF-AWR, PF-AWR -> PF-GRPO, online PF-AWR, PPO on the dense reward (seed 0).
tasks:
  - pfrl_gym/MetaWorld-assembly-v3
  - pfrl_gym/MetaWorld-basketball-v3
  - pfrl_gym/MetaWorld-box-close-v3
  - pfrl_gym/MetaWorld-hand-insert-v3
  - pfrl_gym/MetaWorld-pick-out-of-hole-v3
  - pfrl_gym/MetaWorld-pick-place-wall-v3
  - pfrl_gym/MetaWorld-push-v3
  - pfrl_gym/MetaWorld-shelf-place-v3
seeds: [0, 1, 2]
arms: [bc, pf_awr, bc_grpo, bc_pf_grpo, pf_awr_pf_grpo, pf_awr_online, ppo_dense]
demos: 10
demo_noise: 0.3
demo_steps_after_success: 100
env_kwargs: {relative_positions: true}
offline_steps: 3000
online_steps: 640000
curve_points: 8
hyperparams:
  pf_awr_online: {gradient_steps_per_iteration: 50}
