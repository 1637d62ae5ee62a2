# Online guards pilot (issue #16), variant "credit-0.5": where GRPO has least signal. On the two mw-ft
# tasks whose groups most often all fail (basketball, peg-insert-side: about half the groups in mw-ft's
# seed-0 runs), GRPO against PF-GRPO with graded trajectory rewards: a failed rollout earns 0.5 x the
# share of the way to the goal (the task prototype) it covered at its closest approach, by the field's
# values, so all-fail groups still rank their rollouts (failure_credit 0.5). lambda_prog 0 isolates
# that episode-level use of the field from the per-chunk A_prog (the field still trains every
# iteration). Both arms at the zoo step (learning rate 2e-5, dual clip 3).
description: >
  GRPO vs PF-GRPO with graded trajectory rewards (failure_credit 0.5, lambda_prog 0) on the two mw-ft
  tasks with the most all-fail groups.
tasks: [pfrl_gym/MetaWorld-basketball-v3, pfrl_gym/MetaWorld-peg-insert-side-v3]
seeds: [0]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 10
demo_noise: 0.3
offline_steps: 3000
online_steps: 320000
curve_points: 6
hyperparams:
  bc_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0}
  bc_pf_grpo: {learning_rate: 2.0e-5, dual_clip: 3.0, lambda_prog: 0.0, failure_credit: 0.5}
