# GRPO: the baseline, PF-GRPO with lambda_prog = 0 (--algo grpo fixes it, so it is not set here):
# group-relative advantages of binary success only (METHOD.md, eq. grpo). No Progress-Field work
# runs per iteration (no buffer adds, field updates, scoring or VOC): the field of the pretrained
# run is kept unchanged for save/load. train_field: true trains and diagnoses it anyway (VOC logged,
# the policy update unchanged); PF-GRPO / GRPO wall clock: benchmarks/online_overhead.md.
# Start it from a PF-AWR or BC run: --pretrained logs/pf_awr/<Env>_<k> (policy, field, prototypes
# and the demos in the field's buffer come along; chunk_size is taken from that run).
# Keys: any argument of PFGRPO except lambda_prog (n_groups, group_size, learning_rate, n_epochs,
# batch_size, clip_range_low/high, temperature, pf_updates_per_iteration, ...) plus the zoo keys
#   n_timesteps  env steps (an iteration runs n_groups x group_size full episodes)
#   chunk_size   H (without --pretrained; must equal the pretrained run's)
#   env_kwargs   gym.make kwargs of the rollout and evaluation envs
#   n_demos, demo_noise  demos to collect into the field when starting without --pretrained
# Values and the measurements behind them: benchmarks/zoo_configs.md; the online step size (learning_rate,
# dual_clip): benchmarks/online_guards.md.

default: &default
  n_timesteps: !!float 1e5
  policy: ChunkedPolicy
  chunk_size: 5
  n_groups: 4
  group_size: 8
  learning_rate: !!float 2e-5  # 1e-4 gave approx KL 2.6 per iteration on coffee-pull; benchmarks/online_guards.md
  dual_clip: 3.0
  n_epochs: 4
  batch_size: 256
  temperature: 1.0
  pf_updates_per_iteration: 20
  n_workers: auto  # one rollout process per usable CPU: 1.8x on 2 cores, the same episodes (benchmarks/rollout_throughput.md)
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256}

pfrl_gym/PointReach-v0:  # n_workers stays 1: its physics is too cheap for processes to pay off
  n_timesteps: 20000
  policy: ChunkedPolicy
  chunk_size: 5
  n_groups: 4
  group_size: 8
  learning_rate: !!float 1e-4
  n_epochs: 4
  batch_size: 256
  temperature: 1.0
  pf_updates_per_iteration: 20
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256}

# every Meta-World task (a pattern: an entry for an exact id, like MT10 below, wins over it)
"pfrl_gym/MetaWorld-*-v3": &metaworld
  n_timesteps: !!float 1e5  # the same budget as PF-GRPO, for the comparison
  policy: ChunkedPolicy
  chunk_size: 5
  n_groups: 4
  group_size: 8
  learning_rate: !!float 2e-5  # 1e-4 gave approx KL 2.6 per iteration on coffee-pull; benchmarks/online_guards.md
  dual_clip: 3.0
  n_epochs: 4
  batch_size: 256
  temperature: 1.0
  pf_updates_per_iteration: 20
  n_workers: auto
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256}

pfrl_gym/MetaWorld-MT10-v3:   # Meta-World MT10: the 10 groups of an iteration are one per task
  <<: *metaworld
  n_groups: 10

# ALOHA: a BC start's calibrated std at temperature 1 gave no group of 8 with mixed outcomes (GRPO has
# no signal); 0.25 gave the most (transfer-cube 80%, insertion 30%): benchmarks/rollout_temperature_aloha.md.
# Meta-World keeps 1.0, where it gives the most (63% vs 48% at 0.5): benchmarks/rollout_temperature.md.
pfrl_gym/AlohaTransferCube-v0: &aloha
  <<: *default
  temperature: 0.25
pfrl_gym/AlohaInsertion-v0: *aloha
