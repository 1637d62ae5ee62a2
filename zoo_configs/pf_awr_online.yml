# Online PF-AWR (pfrl_gym.algos.pf_awr.PFAWROnline): PF-RL's conservative online recipe. Each
# iteration collects episodes_per_iteration rollouts with the current policy, adds them (with
# success labels) to the demos and all earlier rollouts, and runs gradient_steps_per_iteration
# PF-AWR steps (field update + advantage-weighted imitation, eq. offline_awbc) with beta 1.5.
# Start it from a PF-AWR or BC run: --pretrained logs/bc/<Env>_<k> (policy, field, prototypes and
# the demos in the field's buffer come along; chunk_size is taken from that run).
# Keys: any argument of PFAWROnline (episodes_per_iteration, group_size, gradient_steps_per_iteration,
# deterministic_rollouts, temperature, beta, weight_max, imitate_failures, batch_size,
# learning_rate, pf_updates_per_step, ...) plus the zoo keys
#   n_timesteps  env steps (rollouts plus expert-correction steps), the same unit as grpo / pf_grpo
#   chunk_size   H (without --pretrained; must equal the pretrained run's)
#   env_kwargs   gym.make kwargs of the rollout and evaluation envs
#   n_demos, demo_noise  demos to collect into the dataset when starting without --pretrained

default:
  n_timesteps: !!float 1e5
  policy: ChunkedPolicy
  chunk_size: 5
  episodes_per_iteration: 8
  group_size: 1
  gradient_steps_per_iteration: 200
  beta: 1.5
  weight_max: 5.0
  batch_size: 256
  learning_rate: !!float 1e-4
  temperature: 1.0
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256}

pfrl_gym/PointReach-v0:
  n_timesteps: 20000
  policy: ChunkedPolicy
  chunk_size: 5
  episodes_per_iteration: 8
  group_size: 1
  gradient_steps_per_iteration: 100
  field_warmup_updates: 200  # a BC start's untrained field: PointReach needs few updates
  beta: 1.5
  weight_max: 20.0
  batch_size: 256
  learning_rate: !!float 3e-4
  temperature: 1.0
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256}

# every Meta-World task (a pattern: an entry for an exact id, like MT10 below, wins over it)
"pfrl_gym/MetaWorld-*-v3": &metaworld
  n_timesteps: !!float 1e5
  policy: ChunkedPolicy
  chunk_size: 5
  episodes_per_iteration: 8
  group_size: 1
  gradient_steps_per_iteration: 200
  beta: 1.5
  weight_max: 5.0         # as PF-AWR's Meta-World entries (1.5 / 20 lost to 1.5 / 5 offline)
  batch_size: 256
  learning_rate: !!float 1e-4
  temperature: 1.0
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256}

pfrl_gym/MetaWorld-MT10-v3:   # Meta-World MT10: an iteration's 10 episodes are one per task
  <<: *metaworld
  episodes_per_iteration: 10
