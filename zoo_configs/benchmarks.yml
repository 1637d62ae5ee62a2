# Benchmark suites of `pfrl-zoo benchmark --suite NAME` (pfrl_gym/zoo/benchmark/suite.py documents every key).
# Every arm of a suite uses the same demonstrations and budgets; hyperparameters are the algorithms'
# zoo configs for the task (zoo_configs/<algo>.yml), overridden per arm by `hyperparams`.
# Arms: bc, pf_awr (offline); bc_grpo, bc_pf_grpo, pf_awr_pf_grpo, pf_awr_online (online, from the
# offline arm named first); ppo_dense (PPO on the env's own reward); progress_heads (VOC of the heads).
# A suite can also be a YAML file of these keys: pfrl-zoo benchmark --suite my_suite.yml

smoke:
  description: >
    PointReach at a budget of minutes: checks that every arm of the protocol runs end to end and
    that the report is written. Its numbers say little about the method.
  tasks: [pfrl_gym/PointReach-v0]
  seeds: [0]
  demos: 20
  demo_noise: 1.0          # PointReach's expert still succeeds at noise 0.5: the field needs failures
  offline_steps: 100
  online_steps: 1600       # one PF-GRPO iteration of 4 groups x 8 episodes x 50 steps
  eval_episodes: 5
  curve_points: 1
  heldout_episodes: 2
  ablations: true          # the paper's loss ablations in progress_heads too (cheap here)
  hyperparams:
    ppo_dense: {n_envs: 2, n_steps: 400, batch_size: 200}
    # 20 instead of 100 imitation steps per iteration: each also updates the field, and the arm's ~6
    # iterations took 60 of the suite's 130 run-seconds (the tests run this suite twice, local and Ray)
    pf_awr_online: {gradient_steps_per_iteration: 20}

mw-dev:
  description: >
    Four Meta-World v3 manipulation tasks that need several phases (reach, grasp, carry, place or
    insert): the development suite of the method at CPU scale.
  tasks:
    - pfrl_gym/MetaWorld-assembly-v3
    - pfrl_gym/MetaWorld-shelf-place-v3
    - pfrl_gym/MetaWorld-pick-place-wall-v3
    - pfrl_gym/MetaWorld-peg-insert-side-v3
  seeds: [0, 1, 2]
  demos: 10
  demo_noise: 0.3
  offline_steps: 3000      # the bc / pf_awr zoo configs' budget (benchmarks/imitation.md measures it)
  online_steps: 32000      # two iterations of 32 full 500-step episodes when nothing succeeds
  curve_points: 2          # evaluations (each of the 50 variations) cost as much env time as training

aloha:
  description: >
    The bimanual ALOHA tasks (two 6-dof arms with grippers, 14-d actions, 300-step episodes):
    transfer the cube from one arm to the other; insert the peg into the socket.
  tasks:
    - pfrl_gym/AlohaTransferCube-v0
    - pfrl_gym/AlohaInsertion-v0
  seeds: [0, 1, 2]
  demos: 50                # at 10 demos every arm scored 0.00; at 50, BC 0.88 / 0.29 (benchmarks/imitation.md)
  demo_noise:              # measured on 10 episodes from seed 1000: transfer 0.8 at 0.3; insertion 0.9 at
    pfrl_gym/AlohaTransferCube-v0: 0.3   # 0.12, 0.4 at 0.13, 0.5 at 0.14, 0.1 at 0.15, 0 from 0.2
    pfrl_gym/AlohaInsertion-v0: 0.14
  offline_steps: 3000      # the bc / pf_awr zoo configs' budget
  online_steps: 25600      # three iterations of 32 episodes (9600 env steps when all reach the 300-step horizon)
  eval_episodes: 50
  curve_points: 2

mt10:
  description: >
    Meta-World MT10 trained as ONE multi-task policy: pfrl_gym/MetaWorld-MT10-v3 puts the ten MT10
    tasks (50 variations each) behind one env, and the policy, the Progress Field (one goal prototype
    per task) and PF-GRPO's groups all read which task it is from the instruction. Every arm trains
    one policy per seed on all ten tasks; the evaluation runs each of the 500 (task, variation)
    starts once, and the per-task table splits it by task.
  tasks: [pfrl_gym/MetaWorld-MT10-v3]
  seeds: [0, 1, 2]
  arms: [bc, pf_awr, bc_grpo, bc_pf_grpo, pf_awr_pf_grpo, pf_awr_online, progress_heads]
  # ppo_dense is left out: SB3's MlpPolicy sees the raw 39 numbers without the instruction, so it
  # could not tell the tasks apart, and it would not be a reference for the other arms.
  demos: 100               # for the whole env: seeds 1000..1099 cycle through the tasks, 10 per task
  demo_noise: 0.3
  offline_steps: 10000     # the bc / pf_awr zoo configs' MT10 budget (benchmarks/imitation.md: BC 0.80)
  online_steps: 120000     # three iterations of 10 groups (one per task) x 8 full 500-step episodes when all fail
  curve_points: 1          # one evaluation of the 500 starts costs about as much env time as an iteration
  heldout_episodes: 20     # two noise-free expert episodes per task

mw-ft:
  description: >
    The paper's regime on Meta-World: online fine-tuning from an SFT start that is competent but not
    finished. The tasks are those whose BC start (10 demos at noise 0.3, seed 0) succeeds 20-80% of the
    time, the 8 closest to 0.5, chosen by benchmarks/select_mw_ft.py (benchmarks/mw-ft/selection.md;
    coffee-push, disassemble, stick-pull and bin-picking are never candidates). Every online arm gets
    at least 20 iterations.
  tasks:
    - pfrl_gym/MetaWorld-assembly-v3
    - pfrl_gym/MetaWorld-basketball-v3
    - pfrl_gym/MetaWorld-box-close-v3
    - pfrl_gym/MetaWorld-coffee-pull-v3
    - pfrl_gym/MetaWorld-hand-insert-v3
    - pfrl_gym/MetaWorld-lever-pull-v3
    - pfrl_gym/MetaWorld-peg-insert-side-v3
    - pfrl_gym/MetaWorld-peg-unplug-side-v3
  seeds: [0, 1, 2]
  arms: [bc, pf_awr, bc_grpo, bc_pf_grpo, pf_awr_pf_grpo, pf_awr_online, ppo_dense]
  demos: 10
  demo_noise: 0.3
  offline_steps: 3000
  online_steps: 320000     # 20 iterations of 4 groups x 8 full 500-step episodes when all fail; more when they succeed
  curve_points: 6
