# PF-GRPO (pfrl_gym.algos.pf_grpo.PFGRPO): online PF-RL, GRPO over groups of rollouts that share
# their start, plus lambda_prog times the per-chunk progress advantage (METHOD.md, eq. sim_advantage).
# Start it from a PF-AWR or BC run: --pretrained logs/pf_awr/<Env>_<k> (policy, field, prototypes
# and the demos in the field's buffer come along; chunk_size is taken from that run).
# Keys: any argument of PFGRPO (n_groups, group_size, lambda_prog, learning_rate, n_epochs,
# batch_size, clip_range_low/high, temperature, pf_updates_per_iteration, ...) plus the zoo keys
#   n_timesteps  env steps (an iteration runs n_groups x group_size full episodes)
#   chunk_size   H (without --pretrained; must equal the pretrained run's)
#   env_kwargs   gym.make kwargs of the rollout and evaluation envs
#   n_demos, demo_noise  demos to collect into the field when starting without --pretrained
# Values and the measurements behind them: benchmarks/zoo_configs.md; the online step size (learning_rate,
# dual_clip): benchmarks/online_guards.md. The advantage stays the paper's raw A_prog (lambda_prog 1, failures
# toward the task prototype): none of the measured alternatives (failure_goal, progress_groups,
# progress_horizon, lambda_prog 0.25, failure_credit) beat GRPO or each other beyond a run's noise
# (benchmarks/online-guards/notes.md, second pilot). On Meta-World the field trains failed rollouts only as
# contrastive negatives (field_kwargs failure_targets: none; the paper's "terminal" asks a time-limited,
# often stalled failure to sit T - t chunks from its own terminal, and its A_prog was mostly noise): on
# mw-ft, seed 0, side by side with GRPO from the same BC starts, this PF-GRPO won 1, tied 4 and lost 3 of
# 8 tasks (mean 0.64 vs GRPO 0.67) where the paper's rule lost 6 and tied 2 (0.51 vs 0.65, 2 seeds, an
# earlier machine): benchmarks/mw-ft-targets-none/notes.md, benchmarks/online-guards/notes.md (third pilot).
# Not measured from PF-AWR starts; MT10 inherits it (benchmarks/mt10/notes.md); ALOHA and PointReach keep the paper's.
# (ALOHA's own entry below changes which groups get A_prog and its credit.)
# On Meta-World every chunk of a rollout gets the rollout's mean A_prog (progress_credit: episode; the paper's
# per-chunk credit is progress_credit: chunk, the class default): summed over a rollout A_prog ranks a group's
# rollouts as success does, but chunk to chunk it jitters at 5-9x that signal (benchmarks/probes/
# mixed_group_ranking.md). From competent BC starts (benchmarks/mw-ft-competent-episode/notes.md, 3 seeds) it
# removed PF-GRPO's fall on handle-pull-side (0.97 vs per-chunk 0.71, GRPO 0.93) and kept door-open's speed;
# from mw-ft's 20-80% starts (benchmarks/mw-ft-targets-none-episode/notes.md, 2 seeds) it is 0.63 vs per-chunk
# 0.615 and GRPO 0.67: no worse than per-chunk credit, still below GRPO. Neither a group baseline on top of it
# (0.636, benchmarks/mw-ft-targets-none-episode-group/notes.md) nor the per-rollout surrogate mean
# (loss_aggregation: episode, benchmarks/mw-ft-targets-none-seqmean/notes.md) did better, so both stay off.
# Graded failure rewards (failure_credit 0.5) with one std per iteration (advantage_normalization: iteration)
# tie GRPO there (0.662 vs 0.673, seed 0), as does the same credit from the env's dense reward, an oracle
# (0.655; benchmarks/mw-ft-targets-none-credit-oracle-iter/notes.md): not made the default.
# On Meta-World the field also ends stalled rollouts (stall_patience: 20, PFGRPO's class default None): a rollout whose
# V toward its task prototype has had no new maximum for 20 decision steps (100 env steps) stops there as a failure,
# so the failures that would run to the 500-step limit stop costing env steps and the budget buys about twice the
# iterations. From mw-ft's BC starts (8 tasks x 2 seeds, benchmarks/mw-ft-stall/notes.md) PF-GRPO with it ends at
# 0.698 against 0.629 without it and GRPO's 0.670, at or above PF-GRPO without it on 14 of 16 runs, and reaches 0.8
# in a median 0.35 of GRPO's env steps where both do; before training it ended none of 46 successes early
# (benchmarks/probes/stall_truncation.md), and the trained runs' final fields 6 of 425
# (benchmarks/probes/stall_truncation_trained.md). With mw-ft's seed 2: 0.685 vs GRPO 0.642 over 24 paired runs
# (benchmarks/mw-ft/notes.md); on three tasks nothing was tuned on 0.92 vs 0.84, 2 seeds
# (benchmarks/mw-ft-dev/notes.md). From mw-ft's PF-AWR starts (seed 0; that probe had their field end 5 of 33
# assembly successes early) PF-GRPO with it goes 0.47 -> 0.69, above the start on all 8 tasks. On MT10 (benchmarks/mt10-long,
# 3 seeds at 640k) it ended 12% of the rollouts early; no run of it there without the stop. Not measured from competent starts.
# Group starts cycle through the variations (start_sampling: cycle, the class default). Drawing them by learnability
# instead (start_sampling: learnability, start_pool: 50; pfrl_gym/algos/start_curriculum.py) halved mw-ft's all-fail
# groups (0.21 -> 0.12) but left success where it was (seed 0: PF-GRPO 0.713 -> 0.738 final, 0.678 -> 0.663 over the
# curve; GRPO 0.673 -> 0.677; benchmarks/mw-ft-starts/notes.md): not a default.
# Success replay (success_replay_steps: 100, success_replay_learning_rate: 0.0003, success_replay_beta: 1.5; off here): after
# each iteration's surrogate epochs, 100 imitation steps on the last ~20k successful decision steps, weighted by
# exp(A_prog / 1.5) (pfrl_gym/algos/pf_grpo/success_replay.py). One seed on mw-ft-held-relative-long's 8 tasks
# (benchmarks/mw-ft-held-relative-long-replay-k100/notes.md): it lifts basketball's plateau and pick-place-wall but
# loses pick-out-of-hole, so it is not a default until more seeds say where it pays. Neither keeping the log-std out of
# the phase (success_replay_trains_log_std: false; pick-out-of-hole 0.76) nor ending the phase at an approx KL of 0.2
# (success_replay_target_kl: 0.2, about 10 steps; 0.70) gives pick-out-of-hole back (0.90 without replay), seed 0:
# benchmarks/mw-ft-held-relative-long-replay-k100-fixstd/notes.md, benchmarks/mw-ft-held-relative-long-replay-k100-kl0.2/notes.md.
# MT10 (seed 0, benchmarks/mt10/notes.md): BC 0.80 -> 0.82 at 120k env steps; at 640k from BC on held, relative-position
# demos (3 seeds, benchmarks/mt10-long/notes.md, stall stop included): BC 0.88 -> PF-GRPO 0.94, GRPO 0.91. Results in benchmarks/ made before 2026-12-17 used
# per-chunk credit: a rerun of those suites reruns their PF-GRPO arms with this default. The entry below is a
# pattern, so every Meta-World task gets these settings, not only the ones this file names.

default: &default
  n_timesteps: !!float 1e5
  policy: ChunkedPolicy
  chunk_size: 5
  n_groups: 4
  group_size: 8
  lambda_prog: 1.0
  learning_rate: !!float 2e-5  # 1e-4 gave approx KL 2.6 per iteration on coffee-pull (benchmarks/online_guards.md); 5e-5: +0.03, within noise (benchmarks/mw-ft-dev/notes.md)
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
  lambda_prog: 1.0
  learning_rate: !!float 1e-4
  n_epochs: 4
  batch_size: 256
  temperature: 1.0
  pf_updates_per_iteration: 20
  field_warmup_updates: 200  # a BC start's untrained field: PointReach needs few updates
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256}

# every Meta-World task (a pattern: an entry for an exact id, like MT10 below, wins over it)
"pfrl_gym/MetaWorld-*-v3": &metaworld
  n_timesteps: !!float 1e5  # door-open from PF-AWR: 0.76 -> 1.00 in about a minute (GRPO: 0.64), measured at lr 1e-4
  policy: ChunkedPolicy
  chunk_size: 5
  n_groups: 4
  group_size: 8
  lambda_prog: 1.0
  learning_rate: !!float 2e-5  # 1e-4 gave approx KL 2.6 per iteration on coffee-pull; benchmarks/online_guards.md
  dual_clip: 3.0
  n_epochs: 4
  batch_size: 256
  temperature: 1.0       # PF-AWR's sampled success on door-open is 0.62: groups are mixed, GRPO has signal
  pf_updates_per_iteration: 20  # 0.56-0.77 s/iteration on CPU: +7.5-9% over a GRPO iteration (benchmarks/online_overhead.md)
  n_workers: auto
  policy_kwargs: {trunk: mlp}
  field_kwargs: {hidden_dim: 256, failure_targets: none}  # applied to a pretrained run's field too
  progress_credit: episode  # each rollout's mean A_prog on all its chunks (see the header)
  stall_patience: 20  # the field ends a rollout after 20 chunks without a new best V toward the prototype (see the header)

pfrl_gym/MetaWorld-MT10-v3:   # Meta-World MT10: the 10 groups of an iteration are one per task
  <<: *metaworld
  n_groups: 10

# ALOHA: a BC start's calibrated std at temperature 1 gave no group of 8 with mixed outcomes (GRPO has
# no signal); 0.25 gave the most (transfer-cube 80%, insertion 30%): benchmarks/rollout_temperature_aloha.md.
# Meta-World keeps 1.0, where it gives the most (63% vs 48% at 0.5): benchmarks/rollout_temperature.md.
# ALOHA: A_prog only in groups with a success and a failure (progress_groups: mixed), each rollout's mean A_prog on
# all its chunks (progress_credit: episode). From the 50-demo BC starts at 192k env steps (benchmarks/aloha-ft/notes.md)
# insertion ended at 0.90 / 0.98 / 0.46 / 0.92 / 0.80 / 0.74 / 0.62 (seeds 0-6, mean 0.77; GRPO 0.77) where the paper's advantage
# ended seeds 0-2 at 0.36 / 0.86 / 0.12 (0.45): A_prog in all-fail groups (81-94% of a weak seed's groups) and its
# per-chunk jitter (std 1.3-1.9 against |A_GRPO| about 1; the field's VOC on failures 0.44 or lower) cost more than
# they gave. A tie with GRPO, not a win. Results in benchmarks/ made before 2026-12-24 used the paper's advantage on ALOHA.
pfrl_gym/AlohaTransferCube-v0: &aloha
  <<: *default
  temperature: 0.25
  progress_groups: mixed
  progress_credit: episode
pfrl_gym/AlohaInsertion-v0: *aloha
