# Online guards pilot (issue #16), variant "targets-none": the "lr" variant's PF-GRPO arm (learning rate 2e-5,
# dual clip 3, A_prog raw) whose field is trained with failure_targets: none: failed rollouts train the field only as contrastive negatives (no TD, step or subgoal term toward their own terminal).
# GRPO is not rerun here: the comparison is the "prototype-diag" variant (GRPO and PF-GRPO of "lr", same machine).
description: >
  PF-GRPO at the zoo step (learning_rate 2e-5, dual_clip 3) whose field is trained with failure_targets: none: failed rollouts train the field only as contrastive negatives (no TD, step or subgoal term toward their own terminal).
tasks: [pfrl_gym/MetaWorld-coffee-pull-v3, pfrl_gym/MetaWorld-hand-insert-v3]
seeds: [0]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0, field_kwargs: {hidden_dim: 256, failure_targets: none}}
