# Issue #16, the cause check after mw-ft-competent-centred and mw-ft-competent-uniform. The probe
# benchmarks/probes/mixed_group_ranking.md (BC starts of mw-ft-competent, fresh rollouts scored as PF-GRPO
# scores them) found that A_prog, summed or averaged over an episode, ranks every (success, failure) pair of a
# mixed group the way success does (agreement 1.00 on handle-pull-side), while its chunk-to-chunk std inside an
# episode is 5.5-6.4 times |A_GRPO|: per chunk the sign of the update is set by the field's jitter, not by the
# outcome. Neither centring nor A_prog only in uniform groups stopped handle-pull-side's fall, and in
# handle-press-side's all-success groups A_prog alone lengthened the episodes. This suite gives every chunk its
# episode's mean A_prog (`progress_credit: episode`): the field's ranking of whole rollouts, without the jitter.
# Same BC starts and protocol as mw-ft-competent (its BC runs are reused: same fingerprint).
description: >
  mw-ft-competent's BC -> PF-GRPO with A_prog as each episode's mean per chunk (progress_credit: episode).
tasks:
  - pfrl_gym/MetaWorld-handle-pull-side-v3
  - pfrl_gym/MetaWorld-handle-press-side-v3
  - pfrl_gym/MetaWorld-door-open-v3
  - pfrl_gym/MetaWorld-handle-pull-v3
  - pfrl_gym/MetaWorld-door-lock-v3
seeds: [0, 1, 2]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
reach_level: 1.0
hyperparams:
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}, progress_credit: episode}
