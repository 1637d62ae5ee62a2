# BC: behaviour cloning, PF-AWR with beta = None (every imitation weight 1; --algo bc fixes it,
# so beta and weight_max are not set here). The field still trains, so a BC run carries one too
# and can start pf_grpo/grpo; BC and PF-AWR cost the same per gradient step.
# Keys: any argument of PFAWR except beta (batch_size, learning_rate, pf_updates_per_step,
# features, field_kwargs, policy_kwargs, ...) plus the zoo keys
#   n_timesteps  policy gradient steps (BC: the field trains after them, final_field_updates;
#                PF-AWR: pf_updates_per_step field updates before each)
#   chunk_size   H, env steps per action chunk (the CLI wraps the env in ActionChunkWrapper)
#   n_demos      scripted-expert episodes collected into the run when neither --dataset nor --demos is given
#   demo_noise   their Gaussian action-noise std (noisy demos give the field failures to learn from)
#   env_kwargs   gym.make kwargs of the demo, training and evaluation envs
# Values and the measurements behind them: benchmarks/imitation.md (issue #15: normalised inputs,
# a 512-wide MLP trunk, lr 3e-4, batches per episode; benchmarks/zoo_configs.md is from the earlier code).

default:
  n_timesteps: 3000
  policy: ChunkedPolicy
  chunk_size: 5
  n_demos: 100
  demo_noise: 0.3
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
  batch_size: 256
  learning_rate: !!float 3e-4
  policy_kwargs: {trunk: mlp, mlp_hidden: [512, 512]}
  field_kwargs: {hidden_dim: 256}

# every Meta-World task (a pattern: an entry for an exact id, like MT10 below, wins over it)
# Opt-in, not yet the default: demo_steps_after_success: 100 with env_kwargs {relative_positions: true} (on this
# run and every run of its chain). mw-dev BC 0.34 -> 0.49 with both (benchmarks/imitation.md). With relative
# positions alone (mw-ft-relative's demos were not held, its suite-file key was ignored), on mw-ft's 8 tasks, 3 seeds:
# BC 0.459 -> 0.550, GRPO 0.642 -> 0.667, PF-GRPO 0.685 -> 0.744 (benchmarks/mw-ft-relative/notes.md).
# Making it the default reruns every Meta-World record in benchmarks/ and mw-ft's task selection.
"pfrl_gym/MetaWorld-*-v3": &metaworld
  n_timesteps: 3000      # the PF-AWR budget, for the comparison (benchmarks/imitation.md)
  policy: ChunkedPolicy
  chunk_size: 5
  n_demos: 100
  demo_noise: 0.3
  batch_size: 256
  learning_rate: !!float 3e-4
  policy_kwargs: {trunk: mlp, mlp_hidden: [512, 512]}
  field_kwargs: {hidden_dim: 256}

pfrl_gym/MetaWorld-MT10-v3:   # Meta-World MT10: one instruction-conditioned policy on all ten tasks
  <<: *metaworld
  n_timesteps: 10000     # ten tasks' data: about as many epochs as 3000 steps give one task
  n_demos: 500           # 50 per task (consecutive seeds cycle through the tasks)
