# The paper's own regime (SFT VLAs at 79-97% success, METHOD.md) on Meta-World, issue #16: online fine-tuning
# from a BC start that is already competent. The tasks are every task of benchmarks/mw-ft/selection.md whose
# BC start (10 demos at noise 0.3, seed 0) succeeded 0.80-0.97 deterministically (door-lock 0.92, door-open
# 0.90, handle-press-side 0.94, handle-pull-side 0.84, handle-pull 0.90; coffee-push, disassemble, stick-pull
# and bin-picking are never candidates). Here most groups of 8 sampled rollouts all succeed, so GRPO has no
# signal on them and A_prog is the only one: the regime where the door-open pilot (PF-AWR start 0.76 ->
# PF-GRPO 1.00, GRPO 0.76) saw PF-GRPO win. Same protocol and PF-GRPO as mw-ft-targets-none (the Meta-World
# zoo default: the field trains failed rollouts as contrastive negatives only).
description: >
  Online fine-tuning from competent BC starts (0.80-0.97): BC -> GRPO vs BC -> PF-GRPO, mw-ft's protocol.
tasks:
  - pfrl_gym/MetaWorld-door-lock-v3
  - pfrl_gym/MetaWorld-door-open-v3
  - pfrl_gym/MetaWorld-handle-press-side-v3
  - pfrl_gym/MetaWorld-handle-pull-side-v3
  - pfrl_gym/MetaWorld-handle-pull-v3
seeds: [0, 1, 2]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
reach_level: 1.0   # every start above 0.8 already: the table counts env steps to solving all 50 variations
hyperparams:
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}}
