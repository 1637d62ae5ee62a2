# Why do GRPO and PF-GRPO lose success against their BC start on mt10? Their updates moved the policy
# far (approx_kl 0.13-0.53 per iteration, clip fraction about 0.5, lr 1e-4 x 4 epochs). This reruns the
# two online arms of the same BC runs with a 13x smaller step (1 epoch, lr 3e-5); everything else,
# demos and BC runs included, is mt10's (copy runs/<Env>/demos and runs/<Env>/bc of benchmarks/mt10
# into the output folder first, so the BC records are reused).
# pfrl-zoo benchmark --suite benchmarks/suites/mt10-small-steps.yml --jobs 2 --out benchmarks/mt10-small-steps
description: >
  mt10's BC -> GRPO and BC -> PF-GRPO arms with a smaller policy step (n_epochs 1, learning_rate 3e-5
  instead of 4 and 1e-4), from the same BC runs: a check of the step-size explanation of their losses.
tasks: [pfrl_gym/MetaWorld-MT10-v3]
seeds: [0, 1, 2]
arms: [bc, bc_grpo, bc_pf_grpo]
demos: 100
demo_noise: 0.3
offline_steps: 4000
online_steps: 120000
curve_points: 1
heldout_episodes: 20
hyperparams:
  bc_grpo: {n_epochs: 1, learning_rate: 3.0e-5}
  bc_pf_grpo: {n_epochs: 1, learning_rate: 3.0e-5}
