# Online guards pilot (issue #16), variant "prototype-diag": the "lr" variant (learning rate 2e-5, dual
# clip 3, A_prog raw, failures toward the task prototype) run again, GRPO and PF-GRPO, on the machine
# that ran the failure-goal / lambda variants: a new machine gave coffee-pull's BC start 0.46 where
# the "lr" runs had 0.48, so the comparison needs its GRPO and PF-GRPO arms from the same machine.
# Its runs also log the dense-reward diagnostics (progress/dense_corr_*, progress/failure_ranking_corr).
description: >
  The "lr" variant (learning_rate 2e-5, dual_clip 3, failures toward the task prototype) rerun on the
  machine of the failure-goal variants, with the dense-reward diagnostics.
tasks: [pfrl_gym/MetaWorld-coffee-pull-v3, pfrl_gym/MetaWorld-hand-insert-v3]
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0}
  bc_pf_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0, failure_goal: prototype}
