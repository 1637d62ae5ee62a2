# Online guards pilot (issue #16), variant "oracle-dense": PF-GRPO whose per-chunk progress term is not the
# Progress Field's but the change of Meta-World's own dense reward over each chunk (progress_source: dense),
# scaled to unit std over the iteration. Privileged information, not the method: it asks whether ANY per-chunk
# progress term can lift GRPO here. If this oracle does not beat GRPO (0.72 coffee-pull, 0.82 hand-insert,
# 0.86 assembly from the same BC starts, benchmarks/mw-ft-targets-none), a better field cannot either, and
# the per-chunk term is not where PF-GRPO's missing edge lies in this regime; if it does, the field's
# per-chunk accuracy (dense_step_corr 0.0-0.3 on failures) is the bottleneck.
description: >
  PF-GRPO at the zoo step with the env's dense-reward change per chunk as the progress term (an oracle).
tasks: [pfrl_gym/MetaWorld-assembly-v3, pfrl_gym/MetaWorld-coffee-pull-v3, pfrl_gym/MetaWorld-hand-insert-v3]
seeds: [0]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {field_kwargs: {hidden_dim: 256, failure_targets: none}, progress_source: dense, progress_scaling: std}
