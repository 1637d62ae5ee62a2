"""Online PF-AWR: PF-RL's conservative online recipe (collect, score with ``A_prog``, retrain by eq. offline_awbc)."""

from __future__ import annotations

import os
from collections import Counter
from collections.abc import Callable, Sequence
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.type_aliases import MaybeCallback, Schedule
from stable_baselines3.common.utils import update_learning_rate

from pfrl_gym.algos.common import as_policy_trajectory, load_trajectories, progress_diagnostics
from pfrl_gym.algos.groups import (
    GroupEpisode,
    GroupRolloutEnv,
    ObservationBatch,
    _n_workers_setting,
    make_group_vec_env,
)
from pfrl_gym.algos.iterations import IterationLearner, timed_phase
from pfrl_gym.algos.pf_awr.pf_awr import PFAWR
from pfrl_gym.algos.pf_awr.recording import StepRecorder, recorded_trajectory
from pfrl_gym.algos.policies import ChunkedPolicy
from pfrl_gym.data.trajectory import Trajectory

__all__ = ["EPISODE_SOURCES", "Intervention", "PFAWROnline"]

#: where a stored episode came from: offline demonstrations, the policy's rollouts, corrections
EPISODE_SOURCES = ("demo", "rollout", "intervention")

Intervention = Callable[["PFAWROnline", Sequence[Trajectory]], Sequence[Trajectory]]
"""``hook(model, failed_rollouts) -> corrections``: called once per iteration with that iteration's failed
rollouts (step-level, raw observations, ``info`` with ``seed``, ``env_id``, ``iteration``); the returned
episodes are added with source ``"intervention"`` (e.g. :class:`~pfrl_gym.algos.pf_awr.ExpertTakeover`)."""


class PFAWROnline(PFAWR, IterationLearner):
    """Online PF-AWR: iterations of collect rollouts, score every chunk with ``A_prog``, retrain (eq. offline_awbc).

    The paper's recipe where interaction is costly (real robots): each iteration

    1. runs ``episodes_per_iteration`` episodes with the current policy (sampled at
       ``temperature``, or its mode with ``deterministic_rollouts``) through the group-rollout
       machinery (:class:`~pfrl_gym.algos.groups.GroupRolloutEnv`; ``group_size`` rollouts share
       a start), and adds them, labelled by success, to the dataset, next to the demonstrations
       and every earlier rollout; an optional ``intervention`` hook adds corrections (source
       ``"intervention"``, mirroring the paper's human-in-the-loop data);
    2. runs ``gradient_steps_per_iteration`` steps of :meth:`PFAWR.train_step` on the whole
       dataset: each one updates the Progress Field (eq. pf_loss; prototypes from the successful
       terminals) and takes one imitation step weighted by
       ``min(exp(A_prog / beta), weight_max)`` (eq. offline_awbc, eq. progress_advantage: own
       terminal as the goal for successes, the task prototype for failures).

    The policy is fine-tuned across iterations (not retrained from scratch), with the
    conservative ``beta = 1.5``.

    Units. Everything is stored at env-step level, as PF-AWR stores demonstrations: a
    :class:`~pfrl_gym.algos.pf_awr.StepRecorder` under the chunk wrapper keeps each rollout's
    raw observations and executed (clipped) env actions, so rollouts, corrections and demos share
    one layout, ``chunk_size = H`` and ``d = (g - t) / H`` chunks, a PF-AWR/BC checkpoint's field
    continues as it is (no rechunking), and imitation targets are the actions that really ran.

    Failed rollouts always train the field (and, through its prototypes, score against the
    task prototype), but are not imitated by default (``imitate_failures=False``; offline PF-AWR
    imitates its failed demonstrations, which are expert actions with unlucky noise).
    Measured on PointReach (H = 2) from BC on 10 clean demos for 150 steps (deterministic
    success 0.11 / 0.07 / 0.08 on 100 held-out starts, seeds 0 / 1 / 2), 8 sampled rollouts and
    100 steps per iteration, beta 1.5: imitating failures with their prototype-goal weights
    learned faster at first (mean success after 10 iterations 0.43 vs 0.29) and then fell
    behind (after 20 / 30 / 40 iterations 0.68 / 0.82 / 0.89 vs 0.76 / 0.90 / 0.93, about
    10k env steps at 40); leaving them out was better or equal on every seed from iteration 30.

    One ``learn`` timestep is one env step (rollouts plus the corrections' env steps);
    callbacks run once per iteration. Logs: everything PF-AWR logs (averaged over the
    iteration's gradient steps), ``rollout/*`` (success rate, episode length, env steps,
    group statistics), ``dataset/*`` (stored episodes and steps, per source), the field's
    value-order correlation on the iteration's rollouts, and each phase's seconds
    (``time/rollout_s``: rollouts, corrections and diagnostics; ``time/update_s``: the ``K``
    gradient steps, field updates included).

    :param policy: ``"ChunkedPolicy"`` or a policy class.
    :param env: an env id, a list of env ids (one task per group, round-robin), or a ready
        :class:`~pfrl_gym.algos.groups.GroupRolloutEnv` whose members hold a ``StepRecorder``.
    :param dataset: demonstrations to start from (Minari path/id or step-level trajectories with
        actions); optional (a ``from_pretrained`` start brings its own in the field's buffer).
    :param episodes_per_iteration: ``N``, rollouts collected per iteration.
    :param group_size: rollouts per shared start (``N`` must be a multiple of it; 1: all starts differ).
    :param gradient_steps_per_iteration: ``K``, weighted imitation steps per iteration.
    :param deterministic_rollouts: collect with the policy's mode instead of samples.
    :param temperature: sampling temperature of the rollouts (std / logit scale).
    :param chunk_size: ``H``, env steps per action chunk of the rollout envs.
    :param env_kwargs: ``gym.make`` arguments of every rollout env.
    :param instruction: the rollout envs' instructions, as in :func:`~pfrl_gym.algos.groups.make_group_vec_env`
        (``True``: each env's own; ``False``: plain state observations).
    :param n_workers: processes the rollout envs step in (1: this one; ``"auto"``: one per usable CPU),
        their ``StepRecorder`` records sent back once per iteration; the same episodes either way.
    :param intervention: optional :data:`Intervention` hook, called each iteration on the failed rollouts.
    :param beta: advantage temperature (1.5: the paper's conservative setting).
    :param imitate_failures: also imitate failed episodes (rollouts and demos), weighted by their
        prototype-goal ``A_prog``.
    :param diagnostics_interval: iterations between VOC diagnostics on the rollouts (0: none).
    :param field_warmup_updates: field updates before the first iteration when the field has never
        trained (a BC start).
    :param others: as :class:`PFAWR`.
    """

    def __init__(
        self,
        policy: str | type[ChunkedPolicy],
        env: str | Sequence[str] | GroupRolloutEnv | None,
        dataset: str | os.PathLike | Sequence[Trajectory] | None = None,
        episodes_per_iteration: int = 8,
        group_size: int = 1,
        gradient_steps_per_iteration: int = 200,
        deterministic_rollouts: bool = False,
        temperature: float = 1.0,
        chunk_size: int = 1,
        env_kwargs: dict[str, Any] | None = None,
        instruction: bool | str | Sequence[str] = True,
        n_workers: int | str = 1,
        intervention: Intervention | None = None,
        beta: float | None = 1.5,
        weight_max: float = 20.0,
        batch_size: int = 256,
        learning_rate: float | Schedule = 3e-4,
        pf_updates_per_step: int = 1,
        features: str = "policy",
        field_kwargs: dict[str, Any] | None = None,
        normalize_weights: bool = False,
        imitate_failures: bool = False,
        max_grad_norm: float = 1.0,
        diagnostics_interval: int = 1,
        field_warmup_updates: int = 1000,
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
            dataset,
            beta=beta,
            weight_max=weight_max,
            batch_size=batch_size,
            learning_rate=learning_rate,
            pf_updates_per_step=pf_updates_per_step,
            features=features,
            field_kwargs=field_kwargs,
            normalize_weights=normalize_weights,
            imitate_failures=imitate_failures,
            max_grad_norm=max_grad_norm,
            diagnostics_interval=diagnostics_interval,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            seed=seed,
            device=device,
            _init_setup_model=False,
        )
        for name, value in (
            ("episodes_per_iteration", episodes_per_iteration),
            ("group_size", group_size),
            ("gradient_steps_per_iteration", gradient_steps_per_iteration),
        ):
            if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < 1:
                raise ValueError(f"{name} must be a positive int, got {value!r}")
        if episodes_per_iteration % group_size:
            raise ValueError(
                f"episodes_per_iteration={episodes_per_iteration} is not a multiple of group_size={group_size}; "
                "each iteration runs whole groups"
            )
        if temperature <= 0:
            raise ValueError(f"temperature must be positive, got {temperature}")
        self.env_spec = None if isinstance(env, GroupRolloutEnv) else env
        self.group_env: GroupRolloutEnv | None = env if isinstance(env, GroupRolloutEnv) else None
        self.episodes_per_iteration, self.group_size = int(episodes_per_iteration), int(group_size)
        self.gradient_steps_per_iteration = int(gradient_steps_per_iteration)
        self.deterministic_rollouts, self.temperature = bool(deterministic_rollouts), float(temperature)
        self.rollout_chunk_size = int(chunk_size)
        self.env_kwargs = dict(env_kwargs or {})
        self.instruction = instruction
        self.n_workers = _n_workers_setting(n_workers)
        self.intervention = intervention
        self.iteration = 0
        self.episode_sources: list[str] = []
        self.field_warmup_updates = int(field_warmup_updates)
        if _init_setup_model:
            self._setup_model()

    # ------------------------------------------------------------------ setup
    def _make_group_env(self) -> GroupRolloutEnv:
        if self.group_env is None:
            if self.env_spec is None:
                raise ValueError("PFAWROnline needs an env: an env id, a list of ids, or a GroupRolloutEnv")
            self.group_env = make_group_vec_env(
                self.env_spec,
                self.episodes_per_iteration // self.group_size,
                self.group_size,
                chunk_size=self.rollout_chunk_size,
                seed=0 if self.seed is None else self.seed,
                env_kwargs=self.env_kwargs,
                instruction=self.instruction,
                base_wrapper=StepRecorder,
                n_workers=self.n_workers,
            )
        self.episodes_per_iteration, self.group_size = self.group_env.num_envs, self.group_env.group_size
        self.rollout_chunk_size = self.group_env.chunk_size
        return self.group_env

    def _setup_model(self) -> None:
        group_env = self._make_group_env()
        self.observation_space, self.action_space = group_env.observation_space, group_env.action_space
        self.n_envs = group_env.num_envs
        # the env's own action size, for a field built before (or without) any dataset
        self.field_kwargs.setdefault("_action_dim", group_env.action_dim // group_env.chunk_size)
        super()._setup_model()
        self.episode_sources = ["demo"] * len(self.progress_field.buffer or ())

    @classmethod
    def from_pretrained(
        cls, path: str | os.PathLike, env: str | Sequence[str] | GroupRolloutEnv, **kwargs: Any
    ) -> PFAWROnline:
        """Start from a PF-AWR / BC checkpoint: its policy, its field (prototypes, and the demos in its buffer).

        The checkpoint's step-level field continues as it is (same ``chunk_size = H``).
        A ``dataset`` given here is added to those demonstrations.
        """
        pretrained = PFAWR.load(path, device=kwargs.get("device", "auto"))
        if kwargs.setdefault("features", pretrained.features) != pretrained.features:
            raise ValueError(
                f"the checkpoint {path} trained its field on features={pretrained.features!r}; "
                f"continuing it with features={kwargs['features']!r} is not possible: drop the argument"
            )
        kwargs.setdefault("chunk_size", pretrained.chunk_size)
        dataset = kwargs.pop("dataset", None)
        model = cls(type(pretrained.policy), env, policy_kwargs=pretrained.policy_kwargs, **kwargs)
        if (
            model.observation_space != pretrained.observation_space
            or model.action_space != pretrained.action_space
            or model.chunk_size != pretrained.chunk_size
        ):
            raise ValueError(
                f"the checkpoint {path} was trained on observation space {pretrained.observation_space}, action "
                f"space {pretrained.action_space} and chunk_size {pretrained.chunk_size}, but the env has "
                f"{model.observation_space}, {model.action_space} and chunk_size {model.chunk_size}; "
                "use the same env id and chunk_size as the pretraining run"
            )
        model.policy.load_state_dict(pretrained.policy.state_dict())
        model.progress_field = pretrained.progress_field
        model.field_kwargs = dict(pretrained.field_kwargs)
        model.episode_sources = ["demo"] * len(model.progress_field.buffer or ())
        if dataset is not None:
            model.add_episodes(load_trajectories(dataset), source="demo")
        return model

    # ------------------------------------------------------------------ data
    def add_episodes(self, trajectories: Sequence[Trajectory], source: str = "intervention") -> None:
        """Add step-level episodes (raw observations, per-step actions, success labels) to the dataset.

        Rollouts, demonstrations and corrections from any source (e.g. the scripted expert
        taking over a stalled rollout, or a person's teleoperation) enter the same buffer the
        field and the policy train on; ``source`` is one of :data:`EPISODE_SOURCES`.
        """
        if source not in EPISODE_SOURCES:
            raise ValueError(f"source must be one of {EPISODE_SOURCES}, got {source!r}")
        step_action_dim = self.field_kwargs["_action_dim"]
        for trajectory in trajectories:
            if trajectory.actions is None or trajectory.actions.shape[1] != step_action_dim:
                got = None if trajectory.actions is None else trajectory.actions.shape
                raise ValueError(
                    f"PF-AWR imitates per-step env actions of size {step_action_dim}, but a {source} episode has "
                    f"actions {got}; record episodes at env-step level (StepRecorder, collect_demos)"
                )
            self.progress_field.add(as_policy_trajectory(trajectory, self.observation_space))
            self.episode_sources.append(source)
        # the buffer evicts the oldest episodes first: keep the labels of the stored ones
        del self.episode_sources[: len(self.episode_sources) - len(self.progress_field.buffer or ())]

    def dataset_counts(self) -> dict[str, int]:
        """Stored episodes per source (every source of :data:`EPISODE_SOURCES`, 0 if none)."""
        counts = Counter(self.episode_sources)
        return {source: counts[source] for source in EPISODE_SOURCES}

    def progress_values(self, trajectories: Sequence[Trajectory]) -> list[np.ndarray | None]:
        """``V_bar(o_t, o_g)`` at every env step of raw-observation episodes (failures: to the task prototype)."""
        flat = [as_policy_trajectory(t, self.observation_space) for t in trajectories]
        return self.progress_field.trajectory_values(flat, self.encoder)

    # ------------------------------------------------------------------ rollouts
    @th.no_grad()
    def _act(self, observations: ObservationBatch) -> tuple[np.ndarray, np.ndarray, None]:
        actions, log_probs, _ = self.policy.forward(
            observations, deterministic=self.deterministic_rollouts, temperature=self.temperature
        )
        return actions.cpu().numpy(), log_probs.cpu().numpy(), None

    def _recorded(self, episode: GroupEpisode, recorded: tuple[np.ndarray, np.ndarray]) -> Trajectory:
        if len(recorded[1]) != episode.env_steps:
            raise RuntimeError(
                f"env {episode.env_index} recorded {len(recorded[1])} env steps for an episode of "
                f"{episode.env_steps}; the StepRecorder must sit under the chunk wrapper of every member env"
            )
        info = {
            "source": "rollout",
            "seed": episode.seed,
            "env_id": self.group_env.env_ids[episode.group],
            "iteration": self.iteration,
        }
        return recorded_trajectory(recorded, episode.success, episode.task, episode.instruction, info)

    def collect_rollouts(self) -> tuple[list[Trajectory], list[Trajectory], dict[str, float]]:
        """One iteration's rollouts and corrections, added to the dataset; returns them and ``rollout/*`` scalars."""
        self.policy.set_training_mode(False)
        episodes, stats = self.group_env.collect_episodes(self._act, self.iteration, terminal_features=False)
        # every member's step records, one pipe round trip per worker when the envs live in workers
        recorded = self.group_env.call_member_wrappers(StepRecorder, "recorded")
        rollouts = [self._recorded(episode, recorded[episode.env_index]) for episode in episodes]
        self.add_episodes(rollouts, source="rollout")
        corrections: list[Trajectory] = []
        if self.intervention is not None:
            corrections = list(self.intervention(self, [t for t in rollouts if not t.success]))
            self.add_episodes(corrections, source="intervention")
        metrics = stats.as_dict()
        metrics.update(
            {
                "rollout/interventions": float(len(corrections)),
                "rollout/intervention_env_steps": float(sum(_expert_steps(t) for t in corrections)),
                "dataset/episodes": float(len(self.progress_field.buffer)),
                "dataset/steps": float(self.progress_field.buffer.num_steps),
                **{f"dataset/{source}_episodes": float(n) for source, n in self.dataset_counts().items()},
            }
        )
        if corrections:
            metrics["rollout/intervention_success_rate"] = float(np.mean([t.success for t in corrections]))
        if self.diagnostics_interval and self.iteration % self.diagnostics_interval == 0:
            flat = [as_policy_trajectory(t, self.observation_space) for t in rollouts]
            metrics.update(progress_diagnostics(self.progress_field, flat, self.encoder, prefix="rollout"))
        return rollouts, corrections, metrics

    # ------------------------------------------------------------------ learn
    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 1,
        tb_log_name: str = "PFAWROnline",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> PFAWROnline:
        """Iterate (collect, then ``K`` PF + weighted imitation steps) until ``total_timesteps`` env steps."""
        total_timesteps, callback = self._start_iterations(
            total_timesteps, callback, tb_log_name, reset_num_timesteps, progress_bar
        )
        callback.on_training_start(locals(), globals())
        warmup = self.warm_up_field(self.field_warmup_updates, self.batch_size, self.encoder)
        while self.num_timesteps < total_timesteps:
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
            update_learning_rate(self.policy.optimizer, self.lr_schedule(self._current_progress_remaining))
            seconds: dict[str, float] = {}
            with timed_phase(seconds, "rollout"):
                rollouts, corrections, metrics = self.collect_rollouts()
            metrics.update(warmup)
            warmup = {}
            with timed_phase(seconds, "update"):
                metrics.update(_mean_metrics([self.train_step() for _ in range(self.gradient_steps_per_iteration)]))
            metrics.update(seconds)
            self._n_updates += self.gradient_steps_per_iteration
            self.num_timesteps += sum(t.num_steps for t in rollouts) + sum(_expert_steps(t) for t in corrections)
            self.iteration += 1
            callback.update_locals(locals())
            if not callback.on_step():
                break
            if log_interval and self.iteration % log_interval == 0:
                metrics["train/n_updates"] = self._n_updates
                metrics["train/learning_rate"] = self.lr_schedule(self._current_progress_remaining)
                self._log_iteration(metrics)
        callback.on_training_end()
        return self

    # -------------------------------------------------------------- persistence
    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "group_env", "intervention"]

    @classmethod
    def load(cls, path, env=None, device="auto", **kwargs) -> PFAWROnline:  # type: ignore[override]
        """Load a run (policy, field with its buffer, sources, counters); ``env`` defaults to the saved env spec.

        The ``intervention`` hook is not saved: pass it again as a keyword argument.
        """
        data, params, _ = load_from_zip_file(path, device=device)
        model = cls(
            data["policy_class"],
            env if env is not None else data["env_spec"],
            episodes_per_iteration=data["episodes_per_iteration"],
            group_size=data["group_size"],
            chunk_size=data["rollout_chunk_size"],
            env_kwargs=data["env_kwargs"],
            instruction=data["instruction"],
            policy_kwargs=data["policy_kwargs"],
            device=device,
            _init_setup_model=False,
        )
        model.__dict__.update(data)
        model.__dict__.update(kwargs)
        sources = list(model.episode_sources)
        model._setup_model()
        model.set_parameters(params, exact_match=True, device=device)
        model.episode_sources = sources
        return model


def _expert_steps(correction: Trajectory) -> int:
    """Env steps a correction added beyond its replayed policy prefix (``info["takeover_step"]``, else all)."""
    return correction.num_steps - int(correction.info.get("takeover_step", 0))


def _mean_metrics(rows: Sequence[dict[str, float]]) -> dict[str, float]:
    """Per-key mean over the iteration's gradient steps (keys missing from a step are averaged over the rest)."""
    keys = dict.fromkeys(key for row in rows for key in row)
    return {key: float(np.mean([row[key] for row in rows if key in row])) for key in keys}
