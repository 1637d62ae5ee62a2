# Issue #16, the next cause check after mw-ft-competent-centred. In mw-ft-competent PF-GRPO won where most
# groups of 8 sampled rollouts all succeed (door-open, handle-pull, door-lock: A_GRPO = 0 there, A_prog is the
# only signal and it shortened the successful episodes) and lost on handle-pull-side, whose very wide BC policy
# (entropy 5.3-5.5) makes 82-84% of its groups mixed; centring A_prog did not stop that loss. The gradient probe
# (benchmarks/probes/gradient_alignment.md) measured A_prog's gradient at 2-4x A_GRPO's norm and nearly orthogonal
# to the success gradient, so in a mixed group it dilutes GRPO's unbiased episode-level credit. This suite keeps
# A_prog only in the groups where GRPO is silent (`progress_groups: uniform`): mixed groups learn from A_GRPO alone.
# Same seeds, BC starts and protocol as mw-ft-competent (its BC runs are reused: same fingerprint). Run on its two
# losing tasks (handle-press-side: seed 0 only; on the other three tasks no group of their starts is mixed, so
# `uniform` is the raw A_prog there): benchmarks/mw-ft-competent-uniform/notes.md.
description: >
  mw-ft-competent's BC -> PF-GRPO with A_prog only in groups without a GRPO signal (progress_groups: uniform).
tasks:
  - pfrl_gym/MetaWorld-handle-press-side-v3
  - pfrl_gym/MetaWorld-handle-pull-side-v3
seeds: [0, 1, 2]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
reach_level: 1.0
hyperparams:
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}, progress_groups: uniform}
