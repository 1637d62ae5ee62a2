"""PF-AWR: offline PF-RL, advantage-weighted imitation with the Progress Field (eq. offline_awbc)."""

from __future__ import annotations

import os
import time
from collections.abc import Sequence
from typing import Any, ClassVar

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import GymEnv, MaybeCallback, Schedule
from stable_baselines3.common.utils import update_learning_rate

from pfrl_gym.algos.common import (
    RawFeatures,
    as_policy_trajectory,
    chunk_geometry,
    load_trajectories,
    make_field,
    progress_diagnostics,
)
from pfrl_gym.algos.policies import ChunkedPolicy
from pfrl_gym.data.buffer import SAMPLE_UNITS, TupleBatch, step_chunks
from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.progress import ProgressField
from pfrl_gym.wrappers.instruction import flat_observation_dim

__all__ = ["PFAWR"]


class PFAWR(BaseAlgorithm):
    """Progress-Field advantage-weighted regression (PF-RL's offline stage, eq. offline_awbc).

    Every gradient step interleaves Progress-Field learning with policy learning on the
    same data (Algorithm 1 of the paper): ``pf_updates_per_step`` updates of ``L_PF``
    (eq. pf_loss) on features ``h = sg[f(o, l)]`` of the current policy trunk (or the raw
    observations), then one imitation step

    ``L_off = E[min(exp(A_prog_t / beta), weight_max) * l_policy(o_t, l, a_{t:t+H-1})]``

    with ``A_prog`` of eq. progress_advantage (own terminal as the goal; prototypes are
    anchored on the successful demonstrations). As the equation reads, failed demonstrations
    are imitated too, weighted by their ``A_prog`` towards the task prototype
    (``imitate_failures``, default on). Measured in benchmarks/imitation.md (3 seeds each):
    where the failures are the expert's own actions with unlucky noise (Meta-World and ALOHA
    demos at noise 0.14-0.3), imitating them raised PF-AWR's mean over six datasets from 0.37
    to 0.41 (shelf-place, 5 of 10 demos failed: 0.16 -> 0.36; ALOHA transfer-cube 0.69 -> 0.96)
    and lowered it where one or two long failures sit among many successes (pick-place-wall
    0.35 -> 0.19, assembly 0.59 -> 0.46). Where failures are near-random actions (PointReach
    at action noise 3.0, tests/test_pf_awr.py) leave them out (``imitate_failures=False``):
    their prototype-goal ``A_prog`` correlated only 0.07-0.23 with their true progress, and
    imitating them made PF-AWR degrade with training.
    ``beta=None`` gives weight 1 to every demonstration: plain behaviour cloning of the
    whole dataset (``imitate_failures=False``: of its successes) through the same code path.
    BC's loss does not read the field, so by default BC trains no field at all (it was 70% of
    a BC step): a BC checkpoint carries the field's data (the demonstrations) untrained, and
    PF-GRPO / online PF-AWR warm it up on the final trunk's features when they start from it
    (``field_warmup_updates``); ``final_field_updates`` trains it at the end of BC instead.
    One ``learn`` timestep is one policy gradient step.

    Imitation as a strong SFT stage needs (issue #15, measured in benchmarks/imitation.md):
    states standardised by the dataset's statistics inside the policy
    (:meth:`ChunkedPolicy.fit_data_statistics`, ``normalize``), batches drawn per episode
    (``imitation_sampling="trajectory"``) so that long failures do not fill them, and, after
    training, the Gaussian std set to the data's spread around the learned mean
    (``calibrate_std``) so that sampled rollouts are as noisy as the demonstrations.

    Paper: "Progress Field Reinforcement Learning" (PF-RL), Sec. "PF-RL Policy Optimization".

    :param policy: ``"ChunkedPolicy"`` or a policy class.
    :param env: the chunked env the policy acts in (``ActionChunkWrapper`` over
        ``InstructionWrapper`` for instruction-conditioned policies); used for spaces and evaluation.
    :param dataset: a Minari dataset path or id, or a list of step-level :class:`~pfrl_gym.data.Trajectory`
        with actions (``collect_demos`` / ``load_demos``).
    :param beta: advantage temperature (0.5 in simulation, 1.5 for conservative updates); ``None`` is BC.
    :param weight_max: clip of the AWR weight (AWR practice; 20).
    :param batch_size: minibatch size of both the field and the policy step.
    :param learning_rate: policy learning rate (or schedule).
    :param pf_updates_per_step: field updates before each policy step (``None``: 1 for PF-AWR,
        whose weights read the field, 0 for BC).
    :param final_field_updates: field updates after the last policy step (``None`` / 0: none;
        PF-GRPO and online PF-AWR warm an untrained field up when they start from the run).
    :param imitation_sampling: what imitation batches are uniform over: ``"trajectory"``
        (each episode equally) or ``"transition"`` (each step equally); see
        :meth:`~pfrl_gym.data.TrajectoryBuffer.sample`.
    :param normalize: fit the policy's input (and Gaussian action) normalisation to the dataset.
    :param calibrate_std: after ``learn``, set the Gaussian log-std to the spread of the
        imitated chunks around the mean (:meth:`ChunkedPolicy.calibrate_std`).
    :param validation_episodes: hold out this many of the imitated demonstrations (the last
        ones) and log their imitation loss and chunk MSE (``validation/*``) at every diagnostics
        interval and at the end: a held-out loss to choose the budget by (not saved with the model).
    :param features: ``"policy"`` (trunk readout, stop-gradient) or ``"raw"`` (flat observations).
    :param field_kwargs: :class:`~pfrl_gym.progress.ProgressField` arguments (``hidden_dim``, ``expectile``, ...).
    :param normalize_weights: divide the clipped weights by their batch mean, so the policy's
        effective learning rate matches BC's (the paper uses the raw weights: default off).
    :param imitate_failures: also imitate failed demonstrations (PF-AWR: weighted by their
        ``A_prog`` towards the task prototype). BC with ``imitate_failures=False`` is success-only BC.
    :param max_grad_norm: policy gradient clipping.
    :param diagnostics_interval: gradient steps between VOC diagnostics (``progress/voc_*``).
    :param policy_kwargs: :class:`~pfrl_gym.algos.ChunkedPolicy` arguments.
    """

    policy_aliases: ClassVar[dict[str, type[BasePolicy]]] = {"ChunkedPolicy": ChunkedPolicy}
    policy: ChunkedPolicy

    def __init__(
        self,
        policy: str | type[ChunkedPolicy],
        env: GymEnv | str | None,
        dataset: str | os.PathLike | Sequence[Trajectory] | None = None,
        beta: float | None = 0.5,
        weight_max: float = 20.0,
        batch_size: int = 256,
        learning_rate: float | Schedule = 3e-4,
        pf_updates_per_step: int | None = None,
        final_field_updates: int | None = None,
        imitation_sampling: str = "trajectory",
        normalize: bool = True,
        calibrate_std: bool = True,
        validation_episodes: int = 0,
        features: str = "policy",
        field_kwargs: dict[str, Any] | None = None,
        normalize_weights: bool = False,
        imitate_failures: bool = True,
        max_grad_norm: float = 1.0,
        diagnostics_interval: int = 500,
        policy_kwargs: dict[str, Any] | None = None,
        tensorboard_log: str | None = None,
        verbose: int = 0,
        seed: int | None = None,
        device: th.device | str = "auto",
        _init_setup_model: bool = True,
    ):
        super().__init__(
            policy,
            env,
            learning_rate,
            policy_kwargs=policy_kwargs,
            tensorboard_log=tensorboard_log,
            verbose=verbose,
            device=device,
            support_multi_env=True,
            seed=seed,
            supported_action_spaces=(spaces.Box,),
        )
        if beta is not None and beta <= 0:
            raise ValueError(f"beta must be positive (or None for plain BC), got {beta}")
        if imitation_sampling not in SAMPLE_UNITS:
            raise ValueError(f"imitation_sampling must be one of {SAMPLE_UNITS}, got {imitation_sampling!r}")
        is_bc = beta is None
        for name, value in (("pf_updates_per_step", pf_updates_per_step), ("final_field_updates", final_field_updates)):
            if value is not None and (isinstance(value, bool) or int(value) != value or value < 0):
                raise ValueError(f"{name} must be a non-negative int, got {value!r}")
        self.dataset = dataset
        self.beta = beta
        self.weight_max = weight_max
        self.batch_size = batch_size
        self.pf_updates_per_step = int((0 if is_bc else 1) if pf_updates_per_step is None else pf_updates_per_step)
        self.final_field_updates = int(final_field_updates or 0)
        self.imitation_sampling = imitation_sampling
        self.normalize = bool(normalize)
        self.calibrate_std = bool(calibrate_std)
        if (
            isinstance(validation_episodes, bool)
            or int(validation_episodes) != validation_episodes
            or validation_episodes < 0
        ):
            raise ValueError(f"validation_episodes must be a non-negative int, got {validation_episodes!r}")
        self.validation_episodes = int(validation_episodes)
        self._validation: tuple[np.ndarray, np.ndarray] | None = None
        self.features = features
        self.field_kwargs = dict(field_kwargs or {})
        self.normalize_weights = normalize_weights
        self.imitate_failures = bool(imitate_failures)
        self.max_grad_norm = max_grad_norm
        self.diagnostics_interval = diagnostics_interval
        self.progress_field: ProgressField
        if _init_setup_model:
            if dataset is None:
                raise ValueError("PFAWR needs a dataset: a Minari dataset path/id or a list of Trajectory")
            self._setup_model()

    # ------------------------------------------------------------------ setup
    def _setup_model(self) -> None:
        self._setup_lr_schedule()
        self.set_random_seed(self.seed)
        self.policy = self.policy_class(
            self.observation_space, self.action_space, self.lr_schedule, **self.policy_kwargs
        ).to(self.device)
        trajectories = [] if self.dataset is None else load_trajectories(self.dataset)
        if any(t.actions is None for t in trajectories):
            raise ValueError(
                "PFAWR imitates actions, but the dataset has trajectories without actions: "
                "collect it with collect_demos or build each Trajectory with actions=..."
            )
        step_action_dim = trajectories[0].actions.shape[1] if trajectories else self.field_kwargs.get("_action_dim", 0)
        self.chunk_size = chunk_geometry(self.action_space, step_action_dim) if step_action_dim else 1
        self.progress_field = make_field(
            self.features,
            feature_dim=self.policy.features_dim,
            observation_dim=flat_observation_dim(self.observation_space),
            chunk_size=self.chunk_size,
            action_dim=step_action_dim,
            device=self.device,
            seed=self.seed,
            field_kwargs={k: v for k, v in self.field_kwargs.items() if not k.startswith("_")},
        )
        self.field_kwargs["_action_dim"] = step_action_dim  # lets load() rebuild the field before its state arrives
        trajectories = self._hold_out(trajectories)
        for trajectory in trajectories:
            self.progress_field.add(as_policy_trajectory(trajectory, self.observation_space))
        if self.normalize and trajectories:
            observations, chunks = self.imitated_data()
            self.policy.fit_data_statistics(observations, chunks)
        self.dataset = None  # now held by the field's buffer (saved with it)

    def _hold_out(self, trajectories: list[Trajectory]) -> list[Trajectory]:
        """Keep the last ``validation_episodes`` imitated demonstrations apart; the rest train."""
        if not self.validation_episodes:
            return trajectories
        imitated = [i for i, t in enumerate(trajectories) if self.imitate_failures or t.success]
        if len(imitated) <= self.validation_episodes:
            raise ValueError(
                f"validation_episodes={self.validation_episodes} would hold out all {len(imitated)} imitated "
                "demonstrations: lower it or give more demonstrations"
            )
        held = set(imitated[-self.validation_episodes :])
        flat = [as_policy_trajectory(trajectories[i], self.observation_space) for i in sorted(held)]
        self._validation = (
            np.concatenate([t.observations[:-1] for t in flat]),
            np.concatenate([step_chunks(t.actions, self.chunk_size) for t in flat]),
        )
        return [t for i, t in enumerate(trajectories) if i not in held]

    def validation_metrics(self) -> dict[str, float]:
        """Imitation loss and chunk MSE of the deterministic policy on the held-out demonstrations."""
        if self._validation is None:
            return {}
        observations, chunks = self._validation
        with th.no_grad():
            targets = th.as_tensor(chunks, device=self.device)
            loss = self.policy.imitation_loss(observations, targets).mean()
            predicted, _, _ = self.policy.forward(observations, deterministic=True)
            mse = (predicted - targets).pow(2).mean()
        return {"validation/imitation_loss": float(loss), "validation/action_mse": float(mse)}

    @property
    def encoder(self):
        """What the field reads observations through: the policy trunk (no grad) or :class:`RawFeatures`."""
        return self.policy.flat_encoder if self.features == "policy" else RawFeatures(self.observation_space)

    # ----------------------------------------------------------------- training
    def sample_imitation_batch(self, batch_size: int) -> TupleBatch:
        """Samples to imitate: per ``imitation_sampling``, from successes only unless ``imitate_failures``."""
        field = self.progress_field
        if field.buffer is None or len(field.buffer) == 0:
            raise ValueError("PFAWR has no data to imitate: give it a dataset")
        return field.buffer.sample(
            batch_size, field.rng, per=self.imitation_sampling, successes_only=not self.imitate_failures
        )

    def imitated_data(self, max_samples: int = 20_000) -> tuple[np.ndarray, np.ndarray]:
        """``(flat observations, action chunks)`` of up to ``max_samples`` imitated steps (all, if fewer)."""
        buffer = self.progress_field.buffer
        batch = buffer.sample(max_samples, np.random.default_rng(0), successes_only=not self.imitate_failures)
        return buffer.observations[batch.t], buffer.action_chunks(batch)

    def train_step(self) -> dict[str, float]:
        """PF updates then one weighted imitation step (eq. pf_loss, eq. offline_awbc)."""
        field = self.progress_field
        self.policy.set_training_mode(True)
        pf_metrics: dict[str, float] = {}
        for _ in range(self.pf_updates_per_step):
            pf_metrics = field.update(self.batch_size, self.encoder)
        batch = self.sample_imitation_batch(self.batch_size)
        observations = th.as_tensor(field.buffer.observations[batch.t], device=self.device)
        chunks = th.as_tensor(field.buffer.action_chunks(batch), device=self.device)
        losses = self.policy.imitation_loss(observations, chunks)
        metrics = {f"progress/{k}": v for k, v in pf_metrics.items()}
        weights, imitated, weight_metrics = self.imitation_weights(batch)
        metrics.update(weight_metrics)
        loss = (weights * losses).sum() / imitated.sum().clamp(min=1)
        self.policy.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        th.nn.utils.clip_grad_norm_(self.policy.parameters(), self.max_grad_norm)
        self.policy.optimizer.step()
        metrics.update({"train/loss": float(loss.detach()), "train/imitation_loss": float(losses.detach().mean())})
        return metrics

    def imitation_weights(self, batch: TupleBatch) -> tuple[th.Tensor, th.Tensor, dict[str, float]]:
        """Per-sample weights of eq. offline_awbc, which samples are imitated, and their statistics.

        ``w = min(exp(A_prog / beta), weight_max)`` on the imitated samples (all for BC, where
        ``w = 1``; successes only unless ``imitate_failures``), 0 elsewhere; divided by the
        imitated mean with ``normalize_weights``. The loss averages over the imitated samples.
        """
        imitated = th.ones(len(batch.t), dtype=th.bool, device=self.device)
        if not self.imitate_failures:
            imitated = th.as_tensor(batch.success, device=self.device)
        weights = imitated.float()
        metrics: dict[str, float] = {}
        if self.beta is None:
            return weights, imitated, metrics
        advantages = self.progress_field.batch_advantages(batch, self.encoder).to(self.device)
        raw = th.exp(advantages / self.beta)
        weights = raw.clamp(max=self.weight_max) * imitated
        if self.normalize_weights and imitated.any():
            weights = weights / weights[imitated].mean()
        metrics["train/imitated_fraction"] = float(imitated.float().mean())
        if imitated.any():
            metrics.update(
                {
                    "progress/advantage_mean": float(advantages[imitated].mean()),
                    "progress/advantage_std": float(advantages[imitated].std(correction=0)),
                    "train/weight_mean": float(weights[imitated].mean()),
                    "train/weight_max": float(weights[imitated].max()),
                    "train/weight_clipped_fraction": float((raw[imitated] > self.weight_max).float().mean()),
                }
            )
        return weights, imitated, metrics

    def learn(
        self,
        total_timesteps: int,
        callback: MaybeCallback = None,
        log_interval: int = 100,
        tb_log_name: str = "PFAWR",
        reset_num_timesteps: bool = True,
        progress_bar: bool = False,
    ) -> PFAWR:
        """Run ``total_timesteps`` gradient steps (callbacks are called after each).

        The last step also runs :meth:`finish_training` before its callbacks, so an evaluation
        or checkpoint at the final step sees the finished model; a run stopped early by a
        callback finishes after the loop.
        """
        total_timesteps, callback = self._setup_learn(
            total_timesteps, callback, reset_num_timesteps, tb_log_name, progress_bar
        )
        callback.on_training_start(locals(), globals())
        finished = False
        while self.num_timesteps < total_timesteps:
            self._update_current_progress_remaining(self.num_timesteps, total_timesteps)
            update_learning_rate(self.policy.optimizer, self.lr_schedule(self._current_progress_remaining))
            metrics = self.train_step()
            self.num_timesteps += 1
            self._n_updates += 1
            last = self.num_timesteps >= total_timesteps
            if last:  # recorded before the callbacks: the step's one row (an evaluation's or ours) holds them
                metrics.update(self.finish_training())
                metrics.update(self._diagnostics_now())
                self._record(metrics)
                finished = True
            if not self._on_step(callback, metrics):
                break
            if not last:
                if self.diagnostics_interval and self.num_timesteps % self.diagnostics_interval == 0:
                    metrics.update(self._diagnostics_now())
                if log_interval and self.num_timesteps % log_interval == 0:
                    self._log(metrics)
        if not finished:
            self._record(self.finish_training())
        callback.on_training_end()
        if self.logger.name_to_value:  # the last step's records, where no evaluation wrote them out
            self.logger.dump(step=self.num_timesteps)
        return self

    def _diagnostics_now(self) -> dict[str, float]:
        metrics = self.validation_metrics()
        if self.progress_field.num_updates:
            metrics.update(self.diagnostics())
        return metrics

    def finish_training(self) -> dict[str, float]:
        """After the last policy step: ``final_field_updates`` of the field, then the std calibration.

        Both come before the callbacks' ``on_training_end`` (the final evaluation and save).
        """
        metrics: dict[str, float] = {}
        start = time.perf_counter()
        for _ in range(self.final_field_updates):
            metrics = {f"progress/{k}": v for k, v in self.progress_field.update(self.batch_size, self.encoder).items()}
        if self.final_field_updates:
            seconds = metrics["time/final_field_updates_s"] = time.perf_counter() - start
            if self.verbose >= 1:
                print(f"trained the progress field for {self.final_field_updates} updates ({seconds:.0f} s)")
        if self.calibrate_std:
            self.policy.calibrate_std(*self.imitated_data())
        std = self.policy.action_std()
        if std is not None:
            metrics["train/action_std"] = float(std.mean())
        return metrics

    def _on_step(self, callback: BaseCallback, metrics: dict[str, float] | None = None) -> bool:
        callback.update_locals({"self": self, "metrics": metrics or {}})
        return callback.on_step()

    def diagnostics(self, max_trajectories: int = 32) -> dict[str, float]:
        """VOC of the field on (up to ``max_trajectories``) stored successes and failures."""
        stored = self.progress_field.buffer.trajectories()[:max_trajectories]
        trajectories = [Trajectory(obs, ok, task) for obs, ok, task in stored]
        return progress_diagnostics(self.progress_field, trajectories, self.encoder)

    def _record(self, metrics: dict[str, float]) -> None:
        for key, value in metrics.items():
            self.logger.record(key, value)
        self.logger.record("train/n_updates", self._n_updates)
        self.logger.record("train/learning_rate", self.lr_schedule(self._current_progress_remaining))
        self.logger.record("time/gradient_steps", self.num_timesteps)

    def _log(self, metrics: dict[str, float]) -> None:
        self._record(metrics)
        self.logger.dump(step=self.num_timesteps)

    # -------------------------------------------------------------- persistence
    def _excluded_save_params(self) -> list[str]:
        return [*super()._excluded_save_params(), "progress_field", "dataset", "_validation"]

    def _get_torch_save_params(self) -> tuple[list[str], list[str]]:
        return ["policy", "policy.optimizer", "progress_field"], []
