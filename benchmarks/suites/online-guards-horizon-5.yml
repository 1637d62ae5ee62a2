# Online guards pilot (issue #16), variant "horizon-5": the "lr" variant's PF-GRPO arm (learning rate 2e-5,
# dual clip 3, A_prog raw) with A_prog measured over 5 chunks (progress_horizon 5: -1 + (V(t+5) - V(t)) / 5).
# GRPO is not rerun here: the comparison is the "prototype-diag" variant (GRPO and PF-GRPO of "lr", same machine).
description: >
  PF-GRPO at the zoo step (learning_rate 2e-5, dual_clip 3) with A_prog measured over 5 chunks (progress_horizon 5: -1 + (V(t+5) - V(t)) / 5).
tasks: [pfrl_gym/MetaWorld-coffee-pull-v3, pfrl_gym/MetaWorld-hand-insert-v3]
seeds: [0]
arms: [bc, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_pf_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0, progress_horizon: 5}
