# SAC (Stable-Baselines3) on the raw env: the off-policy online baseline.
# Keys: any argument of stable_baselines3.SAC, plus the zoo keys n_timesteps (env steps),
# n_envs (parallel envs) and env_kwargs (gym.make kwargs of the training AND evaluation envs).
# Checkpoints (--save-freq) store the replay buffer too, so --resume loses no transition.
# Values and the measurements behind them: benchmarks/zoo_configs.md.

default:
  n_timesteps: !!float 1e6
  policy: MlpPolicy

# PointReach: 50-step episodes, reward 1 only at success. Measured: 0.00 success after 2e4 steps
# (PPO: 1.00 after 1e5); SAC rarely sees a success on this sparse reward. Not tuned further: use PPO here.
pfrl_gym/PointReach-v0:
  n_timesteps: !!float 5e4
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 50000
  learning_starts: 1000
  batch_size: 256
  gamma: 0.98
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto

# NOT measured here (1e6 env steps take hours on 2 cores): common starting values, so that the
# baselines run on the same tasks and env kwargs.
# Meta-World v3, every task (one pattern entry): Meta-World's dense shaped reward, 500-step
# episodes that end at success.
"pfrl_gym/MetaWorld-*-v3": &metaworld
  n_timesteps: !!float 1e6
  policy: MlpPolicy
  learning_rate: !!float 3e-4
  buffer_size: 1000000
  learning_starts: 5000
  batch_size: 256
  gamma: 0.99
  tau: 0.005
  train_freq: 1
  gradient_steps: 1
  ent_coef: auto
  policy_kwargs: {net_arch: [256, 256]}
  env_kwargs: {reward_type: dense}
