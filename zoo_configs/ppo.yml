# PPO (Stable-Baselines3) on the raw env: the standard online baseline.
# Keys: any argument of stable_baselines3.PPO, plus the zoo keys n_timesteps (env steps),
# n_envs (parallel envs) and env_kwargs (gym.make kwargs of the training AND evaluation envs).
# Numbers measured here: benchmarks/zoo_configs.md.

default:
  n_timesteps: !!float 1e6
  policy: MlpPolicy

# PointReach: 50-step episodes, reward 1 only at success. Measured: 1.00 success after 1e5 steps.
pfrl_gym/PointReach-v0:
  n_timesteps: !!float 1e5
  policy: MlpPolicy
  n_envs: 4
  n_steps: 256          # 4 x 256 = 1024 steps (about 20 episodes) per update
  batch_size: 256
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  ent_coef: 0.0

# NOT measured here (1e6 env steps take hours on 2 cores): common starting values, so that the
# baselines run on the same tasks and env kwargs.
# Meta-World v3, every task (one pattern entry), Meta-World's dense shaped reward (reward_type: dense, in [0, 10]),
# 500-step episodes that end at success.
"pfrl_gym/MetaWorld-*-v3": &metaworld
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  n_envs: 4
  n_steps: 500          # one episode per env per update
  batch_size: 500
  n_epochs: 10
  learning_rate: !!float 3e-4
  gamma: 0.99
  gae_lambda: 0.95
  ent_coef: 0.0
  policy_kwargs: {net_arch: [256, 256]}
  env_kwargs: {reward_type: dense}
