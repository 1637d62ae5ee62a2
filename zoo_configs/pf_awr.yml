# PF-AWR (pfrl_gym.algos.pf_awr.PFAWR): offline PF-RL, advantage-weighted imitation of
# demonstrations with the Progress Field (METHOD.md, eq. offline_awbc).
# Keys: any argument of PFAWR (beta, weight_max, batch_size, learning_rate, pf_updates_per_step,
# features, field_kwargs, policy_kwargs, ...) plus the zoo keys
#   n_timesteps  policy gradient steps (BC: the field trains after them, final_field_updates;
#                PF-AWR: pf_updates_per_step field updates before each)
#   chunk_size   H, env steps per action chunk (the CLI wraps the env in ActionChunkWrapper)
#   n_demos      scripted-expert episodes collected into the run when neither --dataset nor --demos is given
#   demo_noise   their Gaussian action-noise std (noisy demos give the field failures to learn from)
#   env_kwargs   gym.make kwargs of the demo, training and evaluation envs
# Values and the measurements behind them: benchmarks/imitation.md (issue #15: normalised inputs,
# a 512-wide MLP trunk, lr 3e-4, batches per episode; benchmarks/zoo_configs.md is from the earlier code).
# The field reads the policy trunk (features: policy, the class default). features: raw (the flat states) scored
# 0.57 vs 0.54 on the mean of 14 imitation datasets, within the seeds' spread and untested online: not the
# default yet (benchmarks/imitation/notes.md, session 20).

default:
  n_timesteps: 3000
  policy: ChunkedPolicy
  chunk_size: 5
  n_demos: 100
  demo_noise: 0.3
  beta: 1.5             # exp(A/0.5) let ~20% of the weights hit the clip and failed on Meta-World
  weight_max: 5.0
  batch_size: 256
  learning_rate: !!float 3e-4
  policy_kwargs: {trunk: mlp, mlp_hidden: [512, 512]}
  field_kwargs: {hidden_dim: 256}

pfrl_gym/PointReach-v0:
  n_timesteps: 1500
  policy: ChunkedPolicy
  chunk_size: 5
  n_demos: 50
  demo_noise: 1.0       # noise 0.5 still succeeds every time: the field needs failures too
  beta: 0.5
  weight_max: 20.0
  batch_size: 256
  learning_rate: !!float 3e-4
  policy_kwargs: {trunk: mlp, mlp_hidden: [512, 512]}
  field_kwargs: {hidden_dim: 256}

# every Meta-World task (a pattern: an entry for an exact id, like MT10 below, wins over it)
"pfrl_gym/MetaWorld-*-v3": &metaworld
  n_timesteps: 3000
  policy: ChunkedPolicy
  chunk_size: 5
  n_demos: 100
  demo_noise: 0.3
  beta: 1.5             # measured before issue #15: 0.5 / 20: 0.00, 1.5 / 20: 0.64, 1.5 / 5: 1.00 on drawer-open
  weight_max: 5.0
  batch_size: 256
  learning_rate: !!float 3e-4
  policy_kwargs: {trunk: mlp, mlp_hidden: [512, 512]}
  field_kwargs: {hidden_dim: 256}

pfrl_gym/MetaWorld-MT10-v3:   # Meta-World MT10: one policy and one field (a prototype per task) on all ten tasks
  <<: *metaworld
  n_timesteps: 10000     # ten tasks' data: about as many epochs as 3000 steps give one task
  n_demos: 500           # 50 per task (consecutive seeds cycle through the tasks)
