"""PF-GRPO: online PF-RL, grouped GRPO with the per-chunk progress advantage (eq. sim_advantage, eq. grpo)."""

from __future__ import annotations

import copy
import os
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch as th
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import MaybeCallback, Schedule

from pfrl_gym.algos.common import (
    RawFeatures,
    as_policy_trajectory,
    load_trajectories,
    make_field,
    progress_diagnostics,
)
from pfrl_gym.algos.groups import (
    GroupEpisode,
    GroupRolloutEnv,
    RolloutStats,
    _n_workers_setting,
    make_group_vec_env,
)
from pfrl_gym.algos.iterations import IterationLearner, timed_phase
from pfrl_gym.algos.pf_grpo.stall import ProgressStallStopper, check_stall_patience
from pfrl_gym.algos.pf_grpo.success_replay import SuccessReplay
from pfrl_gym.algos.policies import ChunkedPolicy, update_policy_learning_rate
from pfrl_gym.algos.start_curriculum import START_SAMPLINGS, StartCurriculum
from pfrl_gym.data.trajectory import Trajectory, decision_rows
from pfrl_gym.progress import ProgressField, advantages_from_values
from pfrl_gym.progress.metrics import rank_correlation

__all__ = [
    "ADVANTAGE_NORMALIZATIONS",
    "FAILURE_GOALS",
    "LOSS_AGGREGATIONS",
    "PROGRESS_CREDITS",
    "PROGRESS_GROUPS",
    "PROGRESS_BASELINES",
    "PROGRESS_SCALINGS",
    "PROGRESS_SOURCES",
    "PFGRPO",
    "clipped_surrogate",
    "dense_levels",
    "dense_progress",
    "dense_reward_agreement",
    "episode_progress",
    "graded_rewards",
    "grpo_advantages",
    "shape_progress_advantages",
]

#: what is subtracted from ``A_prog`` before it joins ``A_GRPO``: nothing (the paper), the mean over
#: the chunks of each group (all of a group's rollouts share their start), or over the whole iteration
PROGRESS_BASELINES = ("none", "group", "iteration")
#: how ``A_prog`` is scaled after the baseline: not at all (the paper), or to unit std (over the same
#: chunks as the baseline; over the iteration when the baseline is ``none``)
PROGRESS_SCALINGS = ("none", "std")
#: how the surrogate is averaged: over chunks (every decision counts once, DAPO's token-level mean),
#: or per episode first (every rollout counts once whatever its length, GRPO's sequence mean)
LOSS_AGGREGATIONS = ("chunk", "episode")
#: what scales ``A_GRPO`` after each group's mean is subtracted (:func:`grpo_advantages`): the group's own
#: reward std (eq. sim_advantage), one std over the group-centred rewards of the iteration's groups that carry
#: a signal, or nothing (Dr. GRPO)
ADVANTAGE_NORMALIZATIONS = ("group", "iteration", "none")
#: the goal a failed rollout's ``A_prog`` is measured toward: the task prototype (the paper), the mean
#: terminal embedding of the successes in its own group (same start; the prototype where the group has
#: none), or no goal at all (failures get ``A_prog = 0``: the progress term refines successes only)
FAILURE_GOALS = ("prototype", "group", "none")
#: where the per-chunk progress term comes from: the Progress Field (eq. progress_advantage, the method),
#: or the change of the env's own dense reward over each chunk (:func:`dense_progress`), a privileged
#: oracle that says what a per-chunk progress term can add where the shaping is a good one
PROGRESS_SOURCES = ("field", "dense")
#: the groups whose rollouts get ``A_prog``: all of them (the paper); only those where ``A_GRPO``
#: is 0 because every rollout succeeded or every one failed (``"uniform"``: the progress term fills GRPO's
#: silence); or only those with both outcomes (``"mixed"``: the progress term refines GRPO's credit and an
#: all-fail group moves nothing, as in GRPO)
PROGRESS_GROUPS = ("all", "uniform", "mixed")
#: the credit ``A_prog`` gives: per chunk (eq. progress_advantage, the paper), or each episode's mean over
#: its chunks given to every chunk of it (:func:`episode_progress`): the field's ranking of whole rollouts
#: without its chunk-to-chunk jitter
PROGRESS_CREDITS = ("chunk", "episode")

#: the success-replay phase measures its KL (``success_replay_target_kl``) every this many steps ...
REPLAY_KL_CHECK_EVERY = 10
#: ... on at most this many of the iteration's decision steps (one forward pass of the policy)
REPLAY_KL_PROBE_ROWS = 2048


def episode_progress(progress: Sequence[np.ndarray]) -> list[np.ndarray]:
    """Each episode's ``A_prog`` replaced by its mean over the episode's chunks, on every chunk.

    Summed over an episode, eq. progress_advantage telescopes to ``-T + V_bar(o_T) - V_bar(o_0)``:
    how much faster (or further) the rollout went than the field's temporal scale expects, which
    ranks a group's rollouts the way success does (``benchmarks/probes/mixed_group_ranking.md``:
    pairwise agreement 1.00 in mixed groups). Per chunk the same term jitters with a within-episode
    std 6.4 times ``|A_GRPO|`` on Meta-World handle-pull-side, which sets the sign of most chunks' advantage. The
    episode mean keeps the first and drops the second; an episode without chunks stays empty.
    """
    return [np.full_like(p, p.mean()) if p.size else p.copy() for p in progress]


def graded_rewards(
    successes: np.ndarray,
    levels: Sequence[np.ndarray | None],
    failure_credit: float,
    goal_level: float = 0.0,
) -> np.ndarray:
    """Trajectory rewards for eq. grpo with partial credit for failures, from a progress level.

    ``R_i = 1`` for a success and ``failure_credit * c_i`` for a failure, where
    ``c_i = clip((max_t L_t - L_0) / (goal_level - L_0), 0, 1)`` is the share of the way from the
    start's level to the goal's that the rollout had covered at its closest approach. For the field
    the level is ``V_bar`` toward the task prototype and the goal's level is 0; for the dense-reward
    oracle (``progress_source="dense"``) it is the env's reward and the goal's level the best any
    rollout of the iteration reached (:func:`dense_levels`). With ``failure_credit < 1`` no failure
    outranks a success; a group whose rollouts all failed then still has a GRPO signal, ranking its
    failures by how near they came. A failure without levels (no prototype yet) gets 0.

    :param successes: ``(n_groups, group_size)`` binary rewards.
    :param levels: the level along each rollout (``V_bar`` from
        :meth:`~pfrl_gym.progress.ProgressField.trajectory_values`, or :func:`dense_levels`),
        group-major like ``successes.ravel()``.
    """
    if not 0.0 <= failure_credit < 1.0:
        raise ValueError(
            f"failure_credit must be in [0, 1) so that no failure outranks a success, got {failure_credit}"
        )
    rewards = np.asarray(successes, dtype=np.float64).copy()
    flat = rewards.reshape(-1)
    if len(levels) != flat.size:
        raise ValueError(f"{flat.size} rollouts but {len(levels)} level sequences")
    for j, trajectory_levels in enumerate(levels):
        if flat[j] or trajectory_levels is None or len(trajectory_levels) < 2:
            continue
        start = float(trajectory_levels[0])
        covered = (float(np.max(trajectory_levels)) - start) / max(goal_level - start, 1e-6)
        flat[j] = failure_credit * float(np.clip(covered, 0.0, 1.0))
    return rewards


def dense_levels(episodes: Sequence[GroupEpisode]) -> tuple[list[np.ndarray], float]:
    """The oracle's progress level of every rollout for :func:`graded_rewards`, and the goal's level.

    The level of a decision step is the env's dense reward over its chunk (Meta-World's is a level
    of task progress, a function of the state); the goal's level is the highest any rollout of the
    iteration reached, so a failure's credit is the share of the best approach it matched.
    Privileged information, as :func:`dense_progress`: it says what ranking failures could add if
    the field ranked them as well as the env's own shaping does.
    """
    levels = [np.asarray(_dense_rewards(e), dtype=np.float64) for e in episodes]
    _require_shaped(changes=any(np.ptp(level) > 0 for level in levels if level.size))
    reached = [float(level.max()) for level in levels if level.size]
    return levels, max(reached, default=0.0)


def _dense_rewards(episode: GroupEpisode) -> np.ndarray:
    if episode.rewards is None:
        raise ValueError("progress_source='dense' needs the rollouts' env rewards; this group env records none")
    return episode.rewards


def _require_shaped(changes: bool) -> None:
    """Raise unless the env reward ``changes`` somewhere in the rollouts (the oracle needs a shaped reward)."""
    if not changes:
        raise ValueError(
            "progress_source='dense' got rollouts whose env reward never changes (a sparse reward): the "
            "oracle needs an env with a dense, shaped reward such as Meta-World's"
        )


def dense_progress(episodes: Sequence[GroupEpisode]) -> list[np.ndarray]:
    """The oracle progress term: how much each chunk raised the env's dense reward.

    Meta-World's dense reward is a level of task progress (a function of the state), so the chunk
    reward ``r_t`` (which ends at ``o_{t+1}``) minus ``r_{t-1}`` is the env's own verdict on chunk
    ``t``, the quantity ``A_prog + 1 = V_bar(o_{t+1}) - V_bar(o_t)`` estimates (0 for the first
    chunk, whose start level is not observed). Privileged information: a diagnostic upper
    reference for the Progress Field, not the method. Its units are the env's, so use it with
    ``progress_scaling="std"``.
    """
    progress = []
    for episode in episodes:
        rewards = np.asarray(_dense_rewards(episode), dtype=np.float64)
        progress.append(np.diff(rewards, prepend=rewards[:1]))
    _require_shaped(changes=any(p.any() for p in progress))
    return progress


def grpo_advantages(successes: np.ndarray, normalization: str = "group", eps: float = 1e-6) -> np.ndarray:
    """``A_GRPO_i = (R_i - mean(R)) / scale`` per group (eq. sim_advantage), 0 for uniform groups.

    ``normalization`` (:data:`ADVANTAGE_NORMALIZATIONS`) picks the scale: each group's own reward
    std (``"group"``, eq. sim_advantage), the std of the group-centred rewards over the iteration's
    groups that are not uniform (``"iteration"``), or none (``"none"``, Dr. GRPO's mean-centred
    form). With binary rewards the three differ only in how groups weigh against each other; with
    graded rewards (``failure_credit``) they differ in kind: a group's own std scales an all-fail
    group whose failures differ by a hair to the same ``+-1`` as a group split by success, while
    the iteration's std keeps every group at its actual spread (and the whole batch at unit
    scale, so the learning rate keeps its meaning).

    :param successes: ``(n_groups, group_size)`` trajectory rewards (binary, or graded).
    """
    if normalization not in ADVANTAGE_NORMALIZATIONS:
        raise ValueError(f"advantage normalization must be one of {ADVANTAGE_NORMALIZATIONS}, got {normalization!r}")
    rewards = np.asarray(successes, dtype=np.float64)
    centred = rewards - rewards.mean(axis=1, keepdims=True)
    std = rewards.std(axis=1, keepdims=True)
    if normalization == "group":
        scale = std + eps
    elif normalization == "iteration":
        signal = centred[std[:, 0] > 0]  # the groups that carry a signal: uniform groups' zeros would shrink it
        scale = (signal.std() if signal.size else 0.0) + eps
    else:
        scale = 1.0
    return np.where(std > 0, centred / scale, 0.0).astype(np.float32)


def shape_progress_advantages(
    progress: Sequence[np.ndarray],
    groups: Sequence[int],
    baseline: str = "none",
    scaling: str = "none",
    clip: float | None = None,
    eps: float = 1e-6,
) -> list[np.ndarray]:
    """Per-chunk ``A_prog`` of each episode after a baseline, a scaling and a clip.

    ``A_prog = -1 + V_bar(o_{t+}) - V_bar(o_t)`` (eq. progress_advantage) has a mean near -1 and a
    per-chunk std of 2-6 on Meta-World (issue #16): added raw to ``A_GRPO`` (about +-1 per group)
    it pushes every sampled chunk down and drowns the group signal. ``baseline="group"`` subtracts
    the mean over each group's chunks, so within a group only the relative progress of its
    rollouts remains (as ``A_GRPO`` is relative within the group); ``scaling="std"`` then divides by
    their std; ``clip`` bounds the result to ``[-clip, clip]``. The defaults leave ``A_prog`` as the
    paper adds it.

    :param progress: ``A_prog`` per episode, each ``(T_i,)``.
    :param groups: the group index of each episode.
    """
    if baseline not in PROGRESS_BASELINES:
        raise ValueError(f"progress baseline must be one of {PROGRESS_BASELINES}, got {baseline!r}")
    if scaling not in PROGRESS_SCALINGS:
        raise ValueError(f"progress scaling must be one of {PROGRESS_SCALINGS}, got {scaling!r}")
    if clip is not None and not clip > 0:
        raise ValueError(f"progress clip must be positive (or None), got {clip!r}")
    groups = np.asarray(groups)
    if len(groups) != len(progress):
        raise ValueError(f"{len(progress)} episodes but {len(groups)} group indices")
    shaped = [np.asarray(p, dtype=np.float64).copy() for p in progress]
    if baseline == "group":
        pools = [np.flatnonzero(groups == g) for g in np.unique(groups)]
    else:
        pools = [np.arange(len(shaped))]
    for pool in pools:
        if len(pool) == 0 or sum(shaped[i].size for i in pool) == 0:
            continue
        values = np.concatenate([shaped[i] for i in pool])
        centre = values.mean() if baseline != "none" else 0.0
        scale = values.std() + eps if scaling == "std" else 1.0
        for i in pool:
            shaped[i] = (shaped[i] - centre) / scale
    if clip is not None:
        shaped = [np.clip(p, -clip, clip) for p in shaped]
    return [p.astype(np.float32) for p in shaped]


def clipped_surrogate(
    ratio: th.Tensor, advantage: th.Tensor, clip_low: float, clip_high: float, dual_clip: float | None = None
) -> th.Tensor:
    """Per-sample clipped surrogate of eq. grpo (to maximise), with an optional dual clip.

    ``min(r A, clip(r, 1 - eps_low, 1 + eps_high) A)``; with ``dual_clip = c > 1``, samples with
    ``A < 0`` take ``max(that, c A)`` (Ye et al. 2020, dual-clip PPO): without it a chunk whose
    ratio has grown large under a negative advantage contributes ``r A``, unbounded in ``r``.
    """
    surrogate = th.min(ratio * advantage, th.clamp(ratio, 1 - clip_low, 1 + clip_high) * advantage)
    if dual_clip is not None:
        surrogate = th.where(advantage < 0, th.max(surrogate, dual_clip * advantage), surrogate)
    return surrogate


def approx_kl(log_ratio: th.Tensor) -> th.Tensor:
    """Mean of ``(r - 1) - log r`` over samples, ``r = exp(log_ratio)``: the low-variance, never negative
    estimator of ``KL(old || new)`` from samples of the old policy (SB3 PPO's ``approx_kl``)."""
    return (th.exp(log_ratio) - 1 - log_ratio).mean()


def _decision_steps(episodes: Sequence[GroupEpisode]) -> tuple[np.ndarray, np.ndarray]:
    """The observations the policy acted on and the chunks it chose, all episodes' decision steps in a row."""
    return np.concatenate([e.observations[:-1] for e in episodes]), np.concatenate([e.actions for e in episodes])


def _rebuilt_with_head(
    field: ProgressField, field_kwargs: dict[str, Any], seed: int | None, path: str | os.PathLike
) -> ProgressField:
    """A new field built from ``field_kwargs`` (another head) holding ``field``'s stored trajectories."""
    if field.num_updates > 0:
        raise ValueError(
            f"the checkpoint {path} holds a trained {field.config.head!r} field; a trained field cannot change "
            f"its head to {field_kwargs['head']!r}: start from a BC run (whose field has not trained) or drop 'head'"
        )
    config = field.config
    rebuilt = ProgressField(
        feature_dim=config.feature_dim,
        chunk_size=config.chunk_size,
        observation_dim=config.observation_dim,
        device=field.device,
        **{"seed": 0 if seed is None else seed, **field_kwargs},
    )
    for observations, success, task in field.buffer.trajectories() if field.buffer is not None else ():
        rebuilt.add(Trajectory(observations, success, task))  # the new buffer copies the rows
    return rebuilt


class PFGRPO(IterationLearner):
    """Progress-Field GRPO (PF-RL's online stage in simulation).

    Each iteration runs one full episode in every env of ``n_groups`` groups of
    ``group_size`` envs that share their initial state; adds the episodes to the
    Progress Field's buffer (next to the offline demonstrations) and updates the field
    ``pf_updates_per_iteration`` times on features of the current policy; then scores
    every decision step with

    ``A_{i,t} = A_GRPO_i + lambda_prog * A_prog_{i,t}``                 (eq. sim_advantage)

    (``A_prog`` from the features cached at rollout time, goal = own terminal for
    successes and the task prototype for failures) and optimises the clipped surrogate
    on the whole-chunk ratio with separate low/high clips (eq. grpo) for ``n_epochs``
    epochs of minibatches. ``lambda_prog=0`` is exactly plain GRPO;
    ``use_grpo_advantage=False`` is the "A_prog only" ablation. One ``learn`` timestep
    is one env step; callbacks are called once per iteration.

    Plain GRPO (``lambda_prog=0``) does no Progress-Field work per iteration (no buffer
    adds, field updates, scoring or VOC), so its wall clock is GRPO's own; the field is
    kept, unchanged, for ``save``/``load``. ``train_field=True`` trains and diagnoses it
    anyway (its VOC on GRPO's rollouts), without changing the policy update. Every
    iteration logs its phases' seconds (``time/rollout_s``, ``time/field_update_s``,
    ``time/scoring_s``, ``time/diagnostics_s``, ``time/policy_update_s``);
    ``benchmarks/online_overhead.md`` measures PF-GRPO against GRPO with them.

    :param policy: ``"ChunkedPolicy"`` or a policy class.
    :param env: an env id, a list of env ids (one task per group, round-robin), or a
        ready :class:`~pfrl_gym.algos.groups.GroupRolloutEnv`.
    :param n_groups: groups per iteration (ignored for a ready group env).
    :param group_size: ``G``, rollouts per group (8 in the paper).
    :param chunk_size: ``H``, env steps per action chunk.
    :param env_kwargs: ``gym.make`` arguments of every env.
    :param n_workers: processes the group envs step in (1: this one; more:
        :class:`~pfrl_gym.algos.rollout_workers.WorkerGroupRolloutEnv`, the same episodes);
        ``"auto"``: one per CPU this process may use (the zoo's Meta-World and ALOHA default).
    :param lambda_prog: weight of ``A_prog`` (1.0; 0 is plain GRPO).
    :param use_grpo_advantage: include ``A_GRPO`` (False: "A_prog only").
    :param learning_rate: policy learning rate (or schedule).
    :param log_std_learning_rate: a constant learning rate of its own for the Gaussian head's
        state-independent log-std (``None``: ``learning_rate``). At the zoo's online rate (2e-5) and
        about 1,200 updates a run the log-std can move by about 0.02, so the rollouts' spread stays
        where BC calibrated it; a larger rate here lets the update sharpen (or widen) exploration
        without also speeding up the mean's steps.
    :param n_epochs: passes over each iteration's decision steps.
    :param batch_size: minibatch size of the policy update.
    :param clip_range_low: ``epsilon_low`` (ratio floor ``1 - epsilon_low``).
    :param clip_range_high: ``epsilon_high`` (ratio ceiling ``1 + epsilon_high``; RLinf uses 0.28).
    :param max_grad_norm: gradient clipping.
    :param target_kl: stop the epochs of an iteration once a minibatch's approx KL to the rollout
        policy exceeds ``1.5 * target_kl`` (SB3 PPO's rule; ``None``: never).
    :param dual_clip: ``c > 1`` of dual-clip PPO for ``A < 0`` (:func:`clipped_surrogate`; ``None``: off).
    :param progress_baseline: ``A_prog`` baseline, one of :data:`PROGRESS_BASELINES`
        (:func:`shape_progress_advantages`).
    :param progress_scaling: ``A_prog`` scaling, one of :data:`PROGRESS_SCALINGS`.
    :param progress_clip: bound of ``|A_prog|`` after baseline and scaling (``None``: none).
    :param failure_goal: what failed rollouts are scored toward, one of :data:`FAILURE_GOALS`
        (``"prototype"``: the paper).
    :param failure_credit: ``kappa`` in ``[0, 1)``: a failed rollout's trajectory reward becomes
        ``kappa`` times the share of the way to the goal it covered (:func:`graded_rewards`), so
        all-fail groups get a GRPO signal; 0 (the paper): binary success. The share comes from the
        field's values (it needs the field trained: ``lambda_prog != 0`` or ``train_field=True``),
        or with ``progress_source="dense"`` from the env's dense reward (:func:`dense_levels`).
    :param advantage_normalization: one of :data:`ADVANTAGE_NORMALIZATIONS`: what scales ``A_GRPO``
        (:func:`grpo_advantages`; ``"group"``: eq. sim_advantage).
    :param progress_horizon: chunks the progress advantage is measured over (1: eq. progress_advantage;
        ``k > 1``: the per-chunk n-step form of :func:`~pfrl_gym.progress.advantages_from_values`).
    :param progress_groups: which groups' rollouts get ``A_prog``, one of :data:`PROGRESS_GROUPS`
        (``"all"``: the paper).
    :param progress_credit: one of :data:`PROGRESS_CREDITS`: ``A_prog`` per chunk (``"chunk"``, the
        paper) or each episode's mean on all its chunks (``"episode"``, :func:`episode_progress`),
        applied before the baseline, scaling and clip.
    :param progress_source: one of :data:`PROGRESS_SOURCES`: the field (the method) or the env's dense
        reward (an oracle diagnostic), for the per-chunk term (:func:`dense_progress`; pair it with
        ``progress_scaling="std"``) and for ``failure_credit`` (:func:`dense_levels`).
    :param loss_aggregation: one of :data:`LOSS_AGGREGATIONS`.
    :param stall_patience: end a rollout once ``V_bar`` toward its task's prototype has not reached a
        new maximum for this many decision steps (:class:`~pfrl_gym.algos.pf_grpo.stall.ProgressStallStopper`):
        the field's judgement that it stalled saves the env steps a failure would spend until its time
        limit; it keeps its failure. ``None`` (the paper): every rollout runs until its env ends it.
        Needs the field trained (it is, whenever this is set).
    :param start_sampling: where the groups start, one of :data:`~pfrl_gym.algos.start_curriculum.START_SAMPLINGS`:
        ``"cycle"`` (every reset seed in turn, :meth:`~pfrl_gym.algos.groups.GroupRolloutEnv.iteration_seeds`)
        or ``"learnability"`` (:class:`~pfrl_gym.algos.start_curriculum.StartCurriculum`: drawn from
        ``start_pool`` seeds per env id, weighted by ``p (1 - p) + start_floor``, ``p`` the start's last
        group success rate), so rollouts go where a group can disagree.
    :param start_pool: the pool of starts per env id for ``"learnability"`` (Meta-World: 50, its variations).
    :param start_floor: the weight every start keeps under ``"learnability"``.
    :param skip_uniform_groups: leave groups whose rollouts all succeeded or all failed out of
        the policy update (dynamic sampling as in DAPO, without refilling): their ``A_GRPO`` is 0,
        so only ``A_prog`` would move them.
    :param success_replay_coef: ``c``, weight of the success-replay term added to every minibatch's loss
        (:class:`~pfrl_gym.algos.pf_grpo.success_replay.SuccessReplay`: the weighted negative log-likelihood of
        earlier successful rollouts' chunks, as online PF-AWR imitates them); 0 (the paper): no replay.
    :param success_replay_steps: ``K``, gradient steps on the replay alone after each iteration's surrogate
        epochs, each on ``batch_size`` replayed steps, with an Adam optimiser of their own at
        ``success_replay_learning_rate`` (0: none). The in-loss term moves the policy no faster than the
        surrogate's learning rate allows; this phase imitates at online PF-AWR's pace.
    :param success_replay_learning_rate: learning rate of the replay phase's optimiser.
    :param success_replay_capacity: decision steps the replay keeps (first in, first out).
    :param success_replay_beta: temperature of the replay's weights ``min(exp(A_prog / beta), w_max)``, with
        ``A_prog`` as scored at rollout time; ``None``: uniform weights (the only choice without a field term,
        ``lambda_prog=0``).
    :param success_replay_weight_max: ``w_max`` of those weights.
    :param success_replay_trains_log_std: whether the replay phase also moves the Gaussian head's
        state-independent log-std. Its NLL steps pull the spread toward the replayed chunks' own spread
        (so rollouts explore less, iteration after iteration); ``False`` leaves the spread to the surrogate
        and moves the rest of the policy only. Only meaningful with ``success_replay_steps`` and a Gaussian head.
    :param success_replay_target_kl: a bound on how far the replay phase moves the policy in one iteration:
        every ``REPLAY_KL_CHECK_EVERY`` steps the approx KL (``E[(r - 1) - log r]``, the surrogate's estimator)
        between the policy as the surrogate left it and the current one is measured on up to
        ``REPLAY_KL_PROBE_ROWS`` of the iteration's own decision steps, and the phase ends once it exceeds this
        value (``None``: the phase always runs its ``success_replay_steps``; its KL is logged either way).
    :param kl_coef: weight of a KL penalty to the starting policy (0: none).
    :param ent_coef: entropy bonus (0: none).
    :param temperature: sampling temperature of rollouts (std / logits scale); the ratio uses the same.
    :param pf_updates_per_iteration: field updates per iteration.
    :param pf_batch_size: field batch size.
    :param field_warmup_updates: field updates before the first iteration when the field has never
        trained (a BC start; :meth:`~pfrl_gym.algos.iterations.IterationLearner.warm_up_field`).
    :param field_holdout_tasks: task names whose offline data (demos, a BC start's buffer) the field
        never trains on (:meth:`~pfrl_gym.progress.ProgressField.hold_out_tasks`; the paper's held-out
        transfer, issue #19): the warm-up learns from the other tasks, and a held-out task's prototype
        is set from its first successful rollouts. Needs a field that has not trained (a BC start or a
        new field).
    :param train_field: add rollouts to the field and train it every iteration; ``None``
        (default) does so exactly when ``lambda_prog != 0`` (the only reader of the field).
        ``True`` with ``lambda_prog=0`` keeps a GRPO run's field learning, for diagnostics.
    :param features: ``"policy"`` (trunk readout) or ``"raw"`` (flat observations) for the field.
    :param demos: offline demonstrations kept in the field's buffer (dataset path/id or trajectories).
    :param progress_field: a field to continue from (e.g. a PF-AWR run's); built here if ``None``.
    :param field_kwargs: :class:`~pfrl_gym.progress.ProgressField` arguments for a new field; of them
        ``failure_targets`` also applies to a given (pretrained) field.
    :param policy_kwargs: :class:`~pfrl_gym.algos.ChunkedPolicy` arguments.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"ChunkedPolicy": ChunkedPolicy}
    policy: ChunkedPolicy

    def __init__(
        self,
        policy: str | type[ChunkedPolicy],
        env: str | Sequence[str] | GroupRolloutEnv | None,
        n_groups: int = 4,
        group_size: int = 8,
        chunk_size: int = 1,
        env_kwargs: dict[str, Any] | None = None,
        n_workers: int | str = 1,
        lambda_prog: float = 1.0,
        use_grpo_advantage: bool = True,
        learning_rate: float | Schedule = 1e-4,
        log_std_learning_rate: float | None = None,
        n_epochs: int = 4,
        batch_size: int = 256,
        clip_range_low: float = 0.2,
        clip_range_high: float = 0.28,
        max_grad_norm: float = 1.0,
        target_kl: float | None = None,
        dual_clip: float | None = None,
        progress_baseline: str = "none",
        progress_scaling: str = "none",
        progress_clip: float | None = None,
        failure_goal: str = "prototype",
        progress_groups: str = "all",
        progress_credit: str = "chunk",
        progress_source: str = "field",
        progress_horizon: int = 1,
        failure_credit: float = 0.0,
        advantage_normalization: str = "group",
        loss_aggregation: str = "chunk",
        stall_patience: int | None = None,
        skip_uniform_groups: bool = False,
        start_sampling: str = "cycle",
        start_pool: int | None = None,
        start_floor: float = 0.02,
        success_replay_coef: float = 0.0,
        success_replay_steps: int = 0,
        success_replay_learning_rate: float = 3e-4,
        success_replay_capacity: int = 20_000,
        success_replay_beta: float | None = None,
        success_replay_weight_max: float = 20.0,
        success_replay_trains_log_std: bool = True,
        success_replay_target_kl: float | None = None,
        kl_coef: float = 0.0,
        ent_coef: float = 0.0,
        temperature: float = 1.0,
        pf_updates_per_iteration: int = 50,
        pf_batch_size: int = 256,
        field_warmup_updates: int = 1000,
        field_holdout_tasks: Sequence[str] = (),
        train_field: bool | None = None,
        features: str = "policy",
        demos: str | os.PathLike | Sequence[Trajectory] | None = None,
        progress_field: ProgressField | None = None,
        field_kwargs: dict[str, Any] | None = None,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        super().__init__(
            policy,
            None,
            learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            seed=seed,
        )
        if not use_grpo_advantage and lambda_prog == 0:
            raise ValueError("use_grpo_advantage=False with lambda_prog=0 leaves no advantage to learn from")
        if target_kl is not None and not target_kl > 0:
            raise ValueError(f"target_kl must be positive (or None), got {target_kl!r}")
        if dual_clip is not None and not dual_clip > 1:
            raise ValueError(f"dual_clip must be > 1 (or None), got {dual_clip!r}")
        if loss_aggregation not in LOSS_AGGREGATIONS:
            raise ValueError(f"loss_aggregation must be one of {LOSS_AGGREGATIONS}, got {loss_aggregation!r}")
        if failure_goal not in FAILURE_GOALS:
            raise ValueError(f"failure_goal must be one of {FAILURE_GOALS}, got {failure_goal!r}")
        shape_progress_advantages([], [], progress_baseline, progress_scaling, progress_clip)  # checks the options
        if progress_groups not in PROGRESS_GROUPS:
            raise ValueError(f"progress_groups must be one of {PROGRESS_GROUPS}, got {progress_groups!r}")
        if progress_horizon < 1:
            raise ValueError(f"progress_horizon must be a positive number of chunks, got {progress_horizon!r}")
        if progress_source not in PROGRESS_SOURCES:
            raise ValueError(f"progress_source must be one of {PROGRESS_SOURCES}, got {progress_source!r}")
        if progress_credit not in PROGRESS_CREDITS:
            raise ValueError(f"progress_credit must be one of {PROGRESS_CREDITS}, got {progress_credit!r}")
        if not success_replay_coef >= 0:
            raise ValueError(f"success_replay_coef must be >= 0 (0: no replay), got {success_replay_coef!r}")
        if not (isinstance(success_replay_steps, int) and success_replay_steps >= 0):
            raise ValueError(f"success_replay_steps must be an int >= 0 (0: none), got {success_replay_steps!r}")
        if not success_replay_learning_rate > 0:
            raise ValueError(f"success_replay_learning_rate must be positive, got {success_replay_learning_rate!r}")
        SuccessReplay(success_replay_capacity, success_replay_beta, success_replay_weight_max)  # checks the options
        self.success_replay_coef = float(success_replay_coef)
        self.success_replay_steps = int(success_replay_steps)
        self.success_replay_learning_rate = float(success_replay_learning_rate)
        self.success_replay_capacity = int(success_replay_capacity)
        self.success_replay_beta = success_replay_beta
        self.success_replay_weight_max = float(success_replay_weight_max)
        self.success_replay_trains_log_std = bool(success_replay_trains_log_std)
        if success_replay_target_kl is not None and not success_replay_target_kl > 0:
            raise ValueError(f"success_replay_target_kl must be positive (or None), got {success_replay_target_kl!r}")
        self.success_replay_target_kl = None if success_replay_target_kl is None else float(success_replay_target_kl)
        if self.replays_successes and success_replay_beta is not None and lambda_prog == 0:
            raise ValueError(
                "success_replay_beta weights replayed steps by A_prog, which plain GRPO (lambda_prog=0) does not "
                "compute: set success_replay_beta=None (uniform weights) or lambda_prog != 0"
            )
        self.failure_goal, self.progress_groups = failure_goal, progress_groups
        self.progress_credit = progress_credit
        self.progress_source = progress_source
        self.progress_horizon = int(progress_horizon)
        graded_rewards(np.zeros((0, 1), dtype=bool), [], failure_credit)  # checks the range
        self.failure_credit = float(failure_credit)
        grpo_advantages(np.zeros((0, 1)), advantage_normalization)  # checks the option
        self.advantage_normalization = advantage_normalization
        self.target_kl, self.dual_clip = target_kl, dual_clip
        self.progress_baseline, self.progress_scaling = progress_baseline, progress_scaling
        self.progress_clip, self.loss_aggregation = progress_clip, loss_aggregation
        self.skip_uniform_groups = bool(skip_uniform_groups)
        self.start_sampling = start_sampling
        self.start_curriculum = _start_curriculum(start_sampling, start_pool, start_floor, seed)
        self.stall_patience = None if stall_patience is None else check_stall_patience(stall_patience)
        self.env_spec = env if not isinstance(env, GroupRolloutEnv) else None
        self.group_env: GroupRolloutEnv | None = env if isinstance(env, GroupRolloutEnv) else None
        self.n_groups, self.group_size, self.chunk_size = n_groups, group_size, chunk_size
        self.env_kwargs = dict(env_kwargs or {})
        self.n_workers = _n_workers_setting(n_workers)
        self.lambda_prog, self.use_grpo_advantage = float(lambda_prog), use_grpo_advantage
        self.n_epochs, self.batch_size = n_epochs, batch_size
        self.log_std_learning_rate = None if log_std_learning_rate is None else float(log_std_learning_rate)
        self.clip_range_low, self.clip_range_high = clip_range_low, clip_range_high
        self.max_grad_norm, self.kl_coef, self.ent_coef = max_grad_norm, kl_coef, ent_coef
        self.temperature = temperature
        self.pf_updates_per_iteration, self.pf_batch_size = pf_updates_per_iteration, pf_batch_size
        self.field_warmup_updates = int(field_warmup_updates)
        if isinstance(field_holdout_tasks, str):
            raise ValueError(f"field_holdout_tasks must be a list of task names, got {field_holdout_tasks!r}")
        self.field_holdout_tasks = tuple(field_holdout_tasks)
        self.train_field = train_field
        self.features = features
        self.field_kwargs = dict(field_kwargs or {})
        self.iteration = 0
        self.progress_field = progress_field
        self._demos = demos
        if _init_setup_model:
            self._setup_model()
            self._hold_out_field_tasks()

    def _hold_out_field_tasks(self) -> None:
        """Remove ``field_holdout_tasks``' offline data from a new run's field (a loaded run's field was saved so)."""
        if self.field_holdout_tasks:
            removed = self.progress_field.hold_out_tasks(self.field_holdout_tasks)
            if self.verbose >= 1:
                print(f"held {list(self.field_holdout_tasks)} out of the progress field: {removed} episodes removed")

    # ------------------------------------------------------------------ setup
    def _make_group_env(self) -> GroupRolloutEnv:
        if self.group_env is None:
            if self.env_spec is None:
                raise ValueError("PFGRPO needs an env: an env id, a list of ids, or a GroupRolloutEnv")
            self.group_env = make_group_vec_env(
                self.env_spec,
                self.n_groups,
                self.group_size,
                chunk_size=self.chunk_size,
                seed=0 if self.seed is None else self.seed,
                env_kwargs=self.env_kwargs,
                n_workers=self.n_workers,
            )
        self.n_groups, self.group_size = self.group_env.n_groups, self.group_env.group_size
        self.chunk_size = self.group_env.chunk_size  # the members' ActionChunkWrapper H
        return self.group_env

    def _setup_model(self) -> None:
        group_env = self._make_group_env()
        self.observation_space, self.action_space = group_env.observation_space, group_env.action_space
        self.n_envs = group_env.num_envs
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        ).to(self.device)
        if self.log_std_learning_rate is not None:
            self.policy.set_log_std_learning_rate(self.log_std_learning_rate)
        if self.progress_field is None:
            self.progress_field = make_field(
                self.features,
                feature_dim=self.policy.features_dim,
                observation_dim=group_env.flat_dim,
                chunk_size=1,
                action_dim=0,
                device=self.device,
                seed=self.seed,
                field_kwargs=self.field_kwargs,
            )
        elif "failure_targets" in self.field_kwargs:  # a training rule, not architecture: applies to a given field
            self.progress_field.set_failure_targets(self.field_kwargs["failure_targets"])
        self.add_demonstrations(self._demos)
        self._demos = None
        self.reference_policy: ChunkedPolicy | None = None
        self.success_replay: SuccessReplay | None = None
        self.success_replay_optimizer: th.optim.Optimizer | None = None
        if self.replays_successes:
            self.success_replay = SuccessReplay(
                self.success_replay_capacity, self.success_replay_beta, self.success_replay_weight_max, self.seed
            )
        if self.success_replay_steps > 0:
            # fused, as the policy's and the field's optimisers: 10 vs 14 ms per replay step on one CPU core
            rate = self.success_replay_learning_rate
            self._success_replay_parameters = self._replay_phase_parameters()
            self.success_replay_optimizer = th.optim.Adam(self._success_replay_parameters, lr=rate, fused=True)

    def add_demonstrations(self, demos: str | os.PathLike | Sequence[Trajectory] | None) -> None:
        """Put step-level demonstrations into the field's buffer, one row per chunk of ``H`` steps."""
        if demos is None:
            return
        for trajectory in load_trajectories(demos):
            flat = as_policy_trajectory(trajectory, self.observation_space)
            rows = decision_rows(len(flat.observations), self.chunk_size)
            self.progress_field.add(Trajectory(flat.observations[rows], flat.success, flat.task))

    @classmethod
    def from_pretrained(
        cls, path: str | os.PathLike, env: str | Sequence[str] | GroupRolloutEnv, **kwargs: Any
    ) -> PFGRPO:
        """Start from a PF-AWR / BC checkpoint: its policy weights, its field (and the demos in it), its prototypes.

        ``field_kwargs={"head": ...}`` naming another head than the checkpoint's (e.g. ``"scalar"``, the
        paper's direct-prediction baseline) builds that head from ``field_kwargs`` and moves the
        checkpoint's data into it; only a field that has not trained (a BC start) can change its head.
        """
        from pfrl_gym.algos.pf_awr import PFAWR

        pretrained = PFAWR.load(path, device=kwargs.get("device", "auto"))
        field = pretrained.progress_field
        field.to_decision_level(pretrained.chunk_size)
        field_kwargs = dict(kwargs.get("field_kwargs") or {})
        if field_kwargs.get("head", field.config.head) != field.config.head:
            field = _rebuilt_with_head(field, field_kwargs, kwargs.get("seed"), path)
        kwargs.setdefault("features", pretrained.features)
        kwargs.setdefault("chunk_size", pretrained.chunk_size)
        model = cls(
            type(pretrained.policy), env, policy_kwargs=pretrained.policy_kwargs, progress_field=field, **kwargs
        )
        if model.observation_space != pretrained.observation_space or model.action_space != pretrained.action_space:
            raise ValueError(
                f"the checkpoint {path} was trained on observation space {pretrained.observation_space} and action "
                f"space {pretrained.action_space}, but the env has {model.observation_space} and {model.action_space}; "
                "use the same env id and chunk_size as the pretraining run"
            )
        model.policy.load_state_dict(pretrained.policy.state_dict())
        return model

    # ------------------------------------------------------------------ rollouts
    @th.no_grad()
    def _act(self, observations: Any) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        actions, log_probs, features = self.policy.forward(observations, temperature=self.temperature)
        return actions.cpu().numpy(), log_probs.cpu().numpy(), features.cpu().numpy()

    def _encoder(self):
        """What the field reads stored observations through: the policy trunk (no grad) or :class:`RawFeatures`."""
        return self.policy.flat_encoder if self.features == "policy" else RawFeatures(self.observation_space)

    def _stopper(self) -> ProgressStallStopper | None:
        """The iteration's :class:`ProgressStallStopper` (``stall_patience``), or ``None``."""
        if self.stall_patience is None:
            return None
        encoder = None if self.features == "policy" else self._encoder()
        return ProgressStallStopper(self.progress_field, self.stall_patience, encoder)

    def _replay_phase_parameters(self) -> list[th.nn.Parameter]:
        """The policy parameters the replay phase steps: all, or all but the Gaussian log-std."""
        if self.success_replay_trains_log_std:
            return list(self.policy.parameters())
        log_std = getattr(self.policy.head, "log_std", None)
        if not isinstance(log_std, th.nn.Parameter):
            raise ValueError(
                "success_replay_trains_log_std=False keeps a Gaussian head's log-std out of the replay phase, but "
                f"this policy's head ({type(self.policy.head).__name__}) has none: use the Gaussian head "
                "(policy_kwargs action_head='gaussian') or leave success_replay_trains_log_std=True"
            )
        return [p for p in self.policy.parameters() if p is not log_std]

    @property
    def replays_successes(self) -> bool:
        """Whether the update reads a :class:`SuccessReplay` (``success_replay_coef`` or ``success_replay_steps``)."""
        return self.success_replay_coef > 0 or self.success_replay_steps > 0

    @property
    def trains_field(self) -> bool:
        """Whether iterations add rollouts to the field and update it.

        ``train_field`` when given, else whether anything reads the field: ``lambda_prog != 0`` or
        ``failure_credit > 0`` or ``stall_patience``.
        """
        if self.train_field is not None:
            return bool(self.train_field)
        return self.lambda_prog != 0 or self.failure_credit > 0 or self.stall_patience is not None

    def collect_and_score(self) -> tuple[list[GroupEpisode], RolloutStats, list[np.ndarray], dict[str, float]]:
        """One iteration's rollouts, field updates and per-step advantages ``A`` (eq. sim_advantage).

        The returned metrics hold each phase's seconds (``time/<phase>_s``).
        """
        self.policy.set_training_mode(False)
        metrics: dict[str, float] = {}
        with timed_phase(metrics, "rollout"):
            episodes, stats = self._collect()
        progress: list[np.ndarray] | None = None
        raw: list[np.ndarray] | None = None
        values: list[np.ndarray | None] | None = None
        if self.trains_field:
            with timed_phase(metrics, "field_update"):
                metrics.update(self._update_field(episodes))
            with timed_phase(metrics, "scoring"):
                # the features cached at rollout time are scored again: no second policy forward
                cached = self.features == "policy"
                scored = [Trajectory(e.features if cached else e.observations, e.success, e.task) for e in episodes]
                score_encoder = None if cached else self._encoder()
                groups = [e.group for e in episodes] if self.failure_goal == "group" else None
                values = self.progress_field.trajectory_values(scored, score_encoder, groups)
                if self.lambda_prog:
                    if self.progress_source == "dense":
                        raw = dense_progress(episodes)
                    else:
                        steps = [e.num_steps for e in episodes]
                        raw = advantages_from_values(values, steps, stride=1, horizon=self.progress_horizon)
                    if self.failure_goal == "none":
                        raw = [a if e.success else np.zeros_like(a) for a, e in zip(raw, episodes, strict=True)]
                    if self.progress_credit == "episode":
                        raw = episode_progress(raw)
                    metrics.update(_statistics("progress/raw_advantage", raw))
                    progress = shape_progress_advantages(
                        raw, [e.group for e in episodes], self.progress_baseline, self.progress_scaling,
                        self.progress_clip,
                    )  # fmt: skip
            with timed_phase(metrics, "diagnostics"):
                if progress is not None:
                    metrics.update(self._progress_metrics(episodes, progress))
                metrics.update(progress_diagnostics(self.progress_field, scored, score_encoder, values=values))
                metrics.update(dense_reward_agreement(episodes, values))
        if self.success_replay is not None:
            self.success_replay.add(episodes, raw)
            metrics.update(self.success_replay.summary())
        rewards = stats.successes
        levels, goal_level = values, 0.0  # the field's V toward the prototype, whose own level is 0
        if self.failure_credit > 0 and self.progress_source == "dense":
            levels, goal_level = dense_levels(episodes)
        if self.failure_credit > 0 and levels is not None:
            rewards = graded_rewards(stats.successes, levels, self.failure_credit, goal_level)
            failed = ~stats.successes
            metrics["rollout/failure_credit_mean"] = float(rewards[failed].mean()) if failed.any() else 0.0
            metrics["rollout/groups_with_signal"] = float((rewards.std(axis=1) > 0).mean())
        group_advantage = grpo_advantages(rewards, self.advantage_normalization).reshape(-1)
        if progress is not None and self.progress_groups != "all":
            silenced = stats.mixed_groups if self.progress_groups == "uniform" else ~stats.mixed_groups
            progress = [np.zeros_like(p) if silenced[e.group] else p for p, e in zip(progress, episodes, strict=True)]
        advantages = []
        for j, episode in enumerate(episodes):
            advantage = np.zeros(episode.num_steps, dtype=np.float32)
            if self.use_grpo_advantage:
                advantage += group_advantage[j]
            if progress is not None:
                advantage += self.lambda_prog * progress[j]
            advantages.append(advantage)
        return episodes, stats, advantages, metrics

    def _collect(self) -> tuple[list[GroupEpisode], RolloutStats]:
        """The iteration's episodes, from the starts ``start_sampling`` picks (recording their outcome)."""
        group_env, curriculum = self.group_env, self.start_curriculum
        seeds = None if curriculum is None else curriculum.draw(group_env.env_ids, group_env.seed)
        episodes, stats = group_env.collect_episodes(self._act, self.iteration, stopper=self._stopper(), seeds=seeds)
        if curriculum is not None:
            curriculum.observe(group_env.env_ids, seeds, group_env.seed, stats.successes)
        return episodes, stats

    def _update_field(self, episodes: Sequence[GroupEpisode]) -> dict[str, float]:
        """Add the rollouts to the field's buffer, then ``pf_updates_per_iteration`` steps on eq. pf_loss."""
        field = self.progress_field
        for episode in episodes:
            field.add(Trajectory(episode.observations, episode.success, episode.task))
        pf_metrics: dict[str, float] = {}
        encoder = self._encoder()
        for _ in range(self.pf_updates_per_iteration):
            pf_metrics = field.update(self.pf_batch_size, encoder)
        return {f"progress/{k}": v for k, v in pf_metrics.items()}

    def _progress_metrics(self, episodes: Sequence[GroupEpisode], progress: Sequence[np.ndarray]) -> dict[str, float]:
        """Statistics of ``A_prog`` and the share of failed rollouts it could score (their task has a prototype)."""
        flat_progress = np.concatenate(progress)
        failed = [self.progress_field.prototype_ready(e.task) for e in episodes if not e.success]
        return {
            "progress/advantage_mean": float(flat_progress.mean()),
            "progress/advantage_std": float(flat_progress.std()),
            "progress/failures_scored": float(np.mean(failed or [1.0])),
        }

    # ------------------------------------------------------------------ update
    def sample_weights(self, episodes: Sequence[GroupEpisode], stats: RolloutStats | None = None) -> np.ndarray:
        """Per-chunk weights of the surrogate's mean: :data:`LOSS_AGGREGATIONS`, uniform groups skipped.

        ``"chunk"`` gives every chunk weight 1; ``"episode"`` gives episode ``i`` weight
        ``mean(T) / T_i`` per chunk, so each episode's chunks together weigh the same. With
        ``skip_uniform_groups``, chunks of groups without a success/failure split weigh 0. The
        weights average 1 over the kept chunks.
        """
        lengths = np.array([e.num_steps for e in episodes], dtype=np.float64)
        keep = np.ones(len(episodes), dtype=bool)
        if self.skip_uniform_groups and stats is not None:
            keep = stats.mixed_groups[[e.group for e in episodes]]
        per_chunk = np.ones(len(episodes)) if self.loss_aggregation == "chunk" else 1.0 / np.maximum(lengths, 1)
        per_chunk = per_chunk * keep
        weights = np.repeat(per_chunk, lengths.astype(np.int64))
        total = weights.sum()
        return (weights * (np.count_nonzero(weights) / total) if total > 0 else weights).astype(np.float32)

    def train(
        self, episodes: Sequence[GroupEpisode], advantages: Sequence[np.ndarray], stats: RolloutStats | None = None
    ) -> dict[str, float]:
        """One iteration's policy update: the surrogate epochs, then the success-replay phase (if any)."""
        metrics = self._train_surrogate(episodes, advantages, stats)
        replay = self.success_replay
        if self.success_replay_optimizer is not None and replay is not None and len(replay):
            metrics.update(self._train_on_success_replay(replay, episodes))
        return metrics

    def _has_learning_signal(self, kept_advantages: np.ndarray, replay: SuccessReplay | None) -> bool:
        """Whether the surrogate's loss has a gradient: a non-zero advantage, or a KL, entropy or replay term."""
        if self.kl_coef > 0 or self.ent_coef != 0 or replay is not None:
            return True
        return bool(np.any(kept_advantages != 0))

    def _train_surrogate(
        self, episodes: Sequence[GroupEpisode], advantages: Sequence[np.ndarray], stats: RolloutStats | None = None
    ) -> dict[str, float]:
        """Clipped-surrogate epochs on the decision steps of one iteration (eq. grpo).

        Guards: ``dual_clip`` bounds the loss of negative advantages, ``target_kl`` stops the
        epochs early, ``sample_weights`` sets the aggregation and skips uniform groups.
        """
        self.policy.set_training_mode(True)
        update_policy_learning_rate(self.policy.optimizer, self.lr_schedule(self._current_progress_remaining))
        device = self.device
        weights_np = self.sample_weights(episodes, stats)
        kept = np.flatnonzero(weights_np > 0)
        metrics = {"train/kept_fraction": float(len(kept) / max(len(weights_np), 1))}
        replay = self.success_replay if self.success_replay_coef > 0 and len(self.success_replay) else None
        kept_advantages = np.concatenate(advantages)[kept]
        if len(kept) == 0 or not self._has_learning_signal(kept_advantages, replay):
            # nothing to learn from: every group uniform and skipped, or every term of the loss with a zero
            # gradient (all groups failed or all succeeded under plain GRPO, or A_prog kept out of them). An
            # optimiser step would still move the policy by Adam's momentum from the last iteration with a signal
            # (ALOHA insertion: approx KL 0.24-0.78 in such iterations, benchmarks/aloha-ft-nosignal/notes.md)
            return {**metrics, "train/n_updates": float(self._n_updates), "train/epochs": 0.0, "train/no_signal": 1.0}
        observations, actions = (th.as_tensor(a[kept], device=device) for a in _decision_steps(episodes))
        old_log_probs = th.as_tensor(np.concatenate([e.log_probs for e in episodes])[kept], device=device)
        advantage = th.as_tensor(kept_advantages, device=device)
        weights = th.as_tensor(weights_np[kept], device=device)
        reference_log_probs = None
        if self.kl_coef > 0:
            with th.no_grad():
                reference_log_probs = self.reference_policy.evaluate_actions(observations, actions, self.temperature)[0]
        losses, kls, clipped, entropies, replay_losses = [], [], [], [], []
        n, epochs, stopped = len(advantage), 0, False
        for _ in range(self.n_epochs):
            for index in th.randperm(n, device=device).split(self.batch_size):
                log_prob, entropy = self.policy.evaluate_actions(observations[index], actions[index], self.temperature)
                log_ratio = log_prob - old_log_probs[index]
                ratio = th.exp(log_ratio)
                with th.no_grad():
                    kl = float(approx_kl(log_ratio))
                if self.target_kl is not None and kl > 1.5 * self.target_kl:
                    stopped = True  # SB3 PPO: this minibatch is not applied
                    break
                surrogate = clipped_surrogate(
                    ratio, advantage[index], self.clip_range_low, self.clip_range_high, self.dual_clip
                )
                loss = -(weights[index] * surrogate).mean() - self.ent_coef * entropy.mean()
                if reference_log_probs is not None:
                    ref_log_ratio = reference_log_probs[index] - log_prob
                    loss = loss + self.kl_coef * (th.exp(ref_log_ratio) - ref_log_ratio - 1).mean()
                if replay is not None:
                    replay_loss = self._success_replay_loss(replay, len(index))
                    loss = loss + self.success_replay_coef * replay_loss
                    replay_losses.append(float(replay_loss.detach()))
                self.policy.optimizer.zero_grad(set_to_none=True)
                loss.backward()
                th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
                self.policy.optimizer.step()
                with th.no_grad():
                    losses.append(float(loss))
                    kls.append(kl)
                    outside = (ratio < 1 - self.clip_range_low) | (ratio > 1 + self.clip_range_high)
                    clipped.append(float(outside.float().mean()))
                    entropies.append(float(entropy.mean()))
                self._n_updates += 1
            if stopped:
                break
            epochs += 1
        if self.verbose >= 1 and stopped:
            print(f"iteration {self.iteration}: early stop in epoch {epochs + 1} at approx KL {kl:.3f}")
        metrics.update(
            {
                "train/policy_loss": float(np.mean(losses)) if losses else float("nan"),
                "train/approx_kl": float(np.mean(kls)) if kls else kl,
                "train/clip_fraction": float(np.mean(clipped)) if clipped else 0.0,
                "train/entropy": float(np.mean(entropies)) if entropies else float("nan"),
                "train/advantage_mean": float(advantage.mean()),
                "train/advantage_std": float(advantage.std()),
                "train/epochs": float(epochs),
                "train/early_stopped": float(stopped),
                "train/no_signal": 0.0,
                "train/n_updates": float(self._n_updates),
            }
        )
        if replay_losses:
            metrics["train/replay_loss"] = float(np.mean(replay_losses))
        return metrics

    def _train_on_success_replay(self, replay: SuccessReplay, episodes: Sequence[GroupEpisode]) -> dict[str, float]:
        """Up to ``success_replay_steps`` imitation steps on the replay alone, with the phase's own optimiser,
        ended early once the policy has moved ``success_replay_target_kl`` from where the surrogate left it."""
        optimizer = self.success_replay_optimizer
        probe = self._replay_kl_probe(episodes)
        losses, kl = [], 0.0
        for step in range(1, self.success_replay_steps + 1):
            loss = self._success_replay_loss(replay, self.batch_size)
            self.policy.zero_grad(set_to_none=True)  # also a frozen log-std's: no stale gradient reaches the surrogate
            loss.backward()
            th.nn.utils.clip_grad_norm_(self._success_replay_parameters, self.max_grad_norm)
            optimizer.step()
            losses.append(float(loss.detach()))
            checks = self.success_replay_target_kl is not None and step % REPLAY_KL_CHECK_EVERY == 0
            if checks or step == self.success_replay_steps:
                kl = self._replay_phase_kl(probe)
                if checks and kl > self.success_replay_target_kl:
                    break
        self.policy.zero_grad(set_to_none=True)
        return {
            "train/replay_phase_loss_first": losses[0],
            "train/replay_phase_loss_last": losses[-1],
            "train/replay_phase_steps": float(len(losses)),
            "train/replay_phase_kl": kl,
        }

    def _replay_kl_probe(self, episodes: Sequence[GroupEpisode]) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Up to ``REPLAY_KL_PROBE_ROWS`` of the iteration's decision steps and their log-probabilities under the
        policy as the surrogate left it: the reference of the replay phase's KL."""
        observations, actions = _decision_steps(episodes)
        if len(actions) > REPLAY_KL_PROBE_ROWS:
            rows = np.random.default_rng(self.iteration).choice(len(actions), REPLAY_KL_PROBE_ROWS, replace=False)
            observations, actions = observations[rows], actions[rows]
        observations = th.as_tensor(observations, device=self.device)
        actions = th.as_tensor(actions, device=self.device)
        with th.no_grad():
            log_probs = self.policy.evaluate_actions(observations, actions, self.temperature)[0]
        return observations, actions, log_probs

    def _replay_phase_kl(self, probe: tuple[th.Tensor, th.Tensor, th.Tensor]) -> float:
        """Approx KL from the probe's reference policy to the current one (the surrogate's estimator)."""
        observations, actions, reference_log_probs = probe
        with th.no_grad():
            log_ratio = self.policy.evaluate_actions(observations, actions, self.temperature)[0] - reference_log_probs
            return float(approx_kl(log_ratio))

    def _success_replay_loss(self, replay: SuccessReplay, batch_size: int) -> th.Tensor:
        """Weighted mean negative log-likelihood of ``batch_size`` replayed successful chunks (``SuccessReplay``)."""
        observations, actions, weights = replay.sample(batch_size, self.device)
        return (weights * self.policy.imitation_loss(observations, actions)).sum() / weights.sum()

    # ------------------------------------------------------------------ learn
    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "PFGRPO",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> PFGRPO:
        """Iterate until ``total_timesteps`` env steps (counted across calls unless reset)."""
        total_timesteps, callback = self._start_iterations(
            total_timesteps, callback, tb_log_name, reset_num_timesteps, progress_bar
        )
        if self.kl_coef > 0 and self.reference_policy is None:
            self.reference_policy = copy.deepcopy(self.policy).requires_grad_(False)
        callback.on_training_start(locals(), globals())
        warmup = {}
        if self.trains_field:
            warmup = self.warm_up_field(self.field_warmup_updates, self.pf_batch_size, self._encoder())
        while self.num_timesteps < total_timesteps:
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
            episodes, stats, advantages, metrics = self.collect_and_score()
            metrics.update(warmup)
            warmup = {}
            with timed_phase(metrics, "policy_update"):
                metrics.update(self.train(episodes, advantages, stats))
            metrics.update(stats.as_dict())
            if self.start_curriculum is not None:
                metrics.update(self.start_curriculum.summary())
            self.num_timesteps += stats.total_env_steps
            self.iteration += 1
            callback.update_locals(locals())
            if not callback.on_step():
                break
            if log_interval and self.iteration % log_interval == 0:
                self._log_iteration(metrics)
        callback.on_training_end()
        return self

    # -------------------------------------------------------------- persistence
    def _excluded_save_params(self) -> list[str]:
        return [
            *super()._excluded_save_params(), "progress_field", "group_env", "reference_policy", "_demos",
            "success_replay", "success_replay_optimizer", "_success_replay_parameters",
        ]  # fmt: skip

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "policy.optimizer", "progress_field"], []

    @classmethod
    def load(cls, path, env=None, device="auto", **kwargs) -> PFGRPO:  # type: ignore[override]
        """Load a PF-GRPO run (policy, field with its buffer, counters); ``env`` defaults to the saved env spec."""
        from stable_baselines3.common.save_util import load_from_zip_file

        data, params, _ = load_from_zip_file(path, device=device)
        model = cls(
            data["policy_class"],
            env if env is not None else data["env_spec"],
            n_groups=data["n_groups"],
            group_size=data["group_size"],
            chunk_size=data["chunk_size"],
            env_kwargs=data["env_kwargs"],
            policy_kwargs=data["policy_kwargs"],
            device=device,
            _init_setup_model=False,
        )
        model.__dict__.update({k: v for k, v in data.items() if k not in ("group_env",)})
        model.__dict__.update(kwargs)
        model.progress_field = None
        model._setup_model()
        model.set_parameters(params, exact_match=True, device=device)
        return model


def dense_reward_agreement(
    episodes: Sequence[GroupEpisode], values: Sequence[np.ndarray | None], prefix: str = "progress"
) -> dict[str, float]:
    """How the field's values follow the env's own reward where that reward is shaped (a diagnostic only).

    Meta-World's dense reward is a level of task progress, so the reward of chunk ``t`` (which
    ends at ``o_{t+1}``) orders states as a good ``V_bar(o_{t+1}, o_g)`` should. Reports the mean
    Spearman correlation of the two along each rollout, over successes and failures apart
    (``dense_corr_success`` / ``dense_corr_failure``); the same for the per-chunk changes, i.e. of
    ``A_prog_t + 1 = V_bar(o_{t+1}) - V_bar(o_t)`` with the change of the chunk reward, ``t >= 1``
    (``dense_step_corr_*``: is each chunk's progress advantage the env's own verdict on that chunk?);
    and, in every group with at least two scored failures, the rank correlation of the failures'
    final values with their final chunk rewards (``failure_ranking_corr``: does the field rank a
    group's failures as the shaping does? that ranking is all ``A_prog`` adds where GRPO has no
    signal). Episodes without values (no goal yet) are skipped; empty when every reward sequence
    is constant (a sparse reward). ``benchmarks/progress_signal.md`` reads these on Meta-World.
    """
    scored = [
        (e, v)
        for e, v in zip(episodes, values, strict=True)
        if v is not None and e.rewards is not None and e.num_steps >= 2
    ]
    if not any(np.ptp(e.rewards) > 0 for e, _ in scored):
        return {}
    metrics: dict[str, float] = {}
    for label, wanted in (("dense_corr_success", True), ("dense_corr_failure", False)):
        chosen = [(e, v) for e, v in scored if e.success == wanted]
        if chosen:
            along = [rank_correlation(v[1 : e.num_steps + 1], e.rewards) for e, v in chosen]
            steps = [rank_correlation(np.diff(v[1 : e.num_steps + 1]), np.diff(e.rewards)) for e, v in chosen]
            metrics[f"{prefix}/{label}"] = float(np.mean(along))
            metrics[f"{prefix}/{label.replace('corr', 'step_corr')}"] = float(np.mean(steps))
    rankings = []
    for group in sorted({e.group for e, _ in scored}):
        failed = [(e, v) for e, v in scored if e.group == group and not e.success]
        if len(failed) >= 2:
            rankings.append(rank_correlation([v[-1] for _, v in failed], [e.rewards[-1] for e, _ in failed]))
    if rankings:
        metrics[f"{prefix}/failure_ranking_corr"] = float(np.mean(rankings))
    return metrics


def _start_curriculum(
    start_sampling: str, start_pool: int | None, start_floor: float, seed: int | None
) -> StartCurriculum | None:
    """The :class:`StartCurriculum` of ``start_sampling="learnability"`` (``None`` for ``"cycle"``)."""
    if start_sampling not in START_SAMPLINGS:
        raise ValueError(f"start_sampling must be one of {START_SAMPLINGS}, got {start_sampling!r}")
    if start_sampling == "cycle":
        return None
    if start_pool is None:
        raise ValueError(
            "start_sampling='learnability' draws from a pool of starts: pass start_pool, the number of distinct "
            "starts per task (50 for pfrl_gym/MetaWorld-*, its variations)"
        )
    return StartCurriculum(start_pool, floor=start_floor, seed=0 if seed is None else seed)


def _statistics(prefix: str, values: Sequence[np.ndarray]) -> dict[str, float]:
    flat = np.concatenate(values) if len(values) else np.zeros(1)
    return {f"{prefix}_mean": float(flat.mean()), f"{prefix}_std": float(flat.std())}
