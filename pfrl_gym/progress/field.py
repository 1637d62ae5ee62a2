"""The Progress Field facade: head, target head, prototypes, buffer and optimiser in one object.

A usage sketch (features are raw observation vectors unless an ``encoder`` is given)::

    pf = ProgressField(feature_dim=4)
    pf.add_trajectory(observations, success=True, task="reach")
    for _ in range(1000):
        metrics = pf.update(batch_size=256)           # one step on L_PF (eq. pf_loss)
    adv = pf.advantage(observations, task="reach", success=False)  # eq. progress_advantage

Features and observations: the buffer stores observation vectors; every
``update``/``advantage``/``value`` call turns them into features ``h`` with the given
``encoder`` (a torch callable run without gradient, e.g. a policy trunk), so the field
always reads the *current* policy's representation (the paper re-extracts ``h`` at
every step). Without an encoder the observation vector is the feature.
"""

from __future__ import annotations

import copy
import os
from collections.abc import Callable, Sequence
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np
import torch

from pfrl_gym.data.buffer import TrajectoryBuffer, TupleBatch
from pfrl_gym.data.trajectory import TaskKey, Trajectory, check_finite, decision_rows
from pfrl_gym.progress.baselines import DirectScalarHead, MLPReadoutHead
from pfrl_gym.progress.head import ProgressFieldHead, ValueHead
from pfrl_gym.progress.losses import (
    expectile_td_loss,
    goal_contrastive_loss,
    step_calibration_loss,
    td_residual,
)
from pfrl_gym.progress.prototypes import GoalPrototypes

__all__ = [
    "ProgressField",
    "ProgressFieldConfig",
    "LOSS_TERMS",
    "PAPER_TERMS",
    "ABLATIONS",
    "FAILURE_TARGETS",
    "Encoder",
    "advantages_from_values",
]

Encoder = Callable[[torch.Tensor], torch.Tensor]

#: switchable terms of eq. pf_loss: "td" and "step" act on the goal branch and, with
#: "sub", on the subgoal branch too; "con" is the goal InfoNCE. "stitch" (not the paper's,
#: off unless named) adds expectile TD toward goals drawn from any stored trajectory, as
#: HILP does, so distances between states that no single episode joins are learned too.
LOSS_TERMS = ("td", "step", "con", "sub", "stitch")
#: the terms of eq. pf_loss, enabled when ``losses`` is not given
PAPER_TERMS = ("td", "step", "con", "sub")
#: the paper's ablations (Table "Progress Field training objectives") by name
ABLATIONS: dict[str, tuple[str, ...]] = {
    "full": ("td", "step", "con", "sub"),
    "no_td": ("step", "con", "sub"),
    "no_step": ("td", "con", "sub"),
    "no_con": ("td", "step", "sub"),
    "no_sub": ("td", "step", "con"),
    "td_only": ("td",),
}


@dataclass
class _Goals:
    """The distinct terminals of a batch: which one each sample uses, and their labels."""

    of_sample: torch.Tensor
    success: torch.Tensor
    task: torch.Tensor


HEADS = {"field": ProgressFieldHead, "scalar": DirectScalarHead, "readout": MLPReadoutHead}
#: what a FAILED trajectory's samples train toward their own terminal (successes always use eq. pf_td and
#: eq. pf_step): ``"terminal"`` both terms as for successes (the paper: a failure's terminal is "where it
#: ended"); ``"upper"`` eq. pf_step as an upper bound only, ``L = relu(-V - d)^2`` (the failure shows the
#: terminal is at most ``d`` chunks away; a shorter way may exist, e.g. when it stalled); ``"none"`` no
#: TD, step or subgoal term for failures (they enter the field only as contrastive negatives)
FAILURE_TARGETS = ("terminal", "upper", "none")
#: what a SUCCESSFUL trajectory's eq. pf_step asks: ``"terminal"`` the exact count of chunks to its own
#: terminal (the paper: a demonstration's pace is the calibrated one); ``"upper"`` that count as an upper
#: bound on the distance, ``L = relu(-V - d)^2``, for data whose successes are hindsight relabels of
#: wandering episodes (a goal env's "reached where it ended"), where a shorter way usually exists
SUCCESS_TARGETS = ("terminal", "upper")


@dataclass
class ProgressFieldConfig:
    """Everything needed to rebuild a :class:`ProgressField` (saved with it)."""

    feature_dim: int
    chunk_size: int = 1
    embed_dim: int = 32
    hidden_dim: int = 512
    n_blocks: int = 2
    expectile: float = 0.7
    contrastive_temperature: float = 0.05
    lambda_sub: float = 1.0
    lambda_stitch: float = 1.0
    target_tau: float = 0.005
    lr: float = 3e-4
    weight_decay: float = 1e-2
    prototype_momentum: float = 0.95
    losses: tuple[str, ...] = PAPER_TERMS
    head: str = "field"
    capacity: int = 1_000_000
    observation_dim: int | None = None
    action_dim: int = 0
    failure_targets: str = "terminal"
    success_targets: str = "terminal"
    seed: int = 0


class ProgressField:
    """Goal-conditioned value geometry ``V(o_t, o_g) = -||Phi(h_t) - Phi(h_g)||`` and its training.

    :param feature_dim: size of the features ``h`` the head reads (the encoder's output size,
        or the observation size without an encoder).
    :param chunk_size: ``H``, stored steps per action chunk: ``t+ = t + H``, ``d = (g - t) / H``.
    :param embed_dim: progress-space size (32).
    :param hidden_dim: residual MLP width (512).
    :param n_blocks: residual blocks of the head.
    :param expectile: ``tau`` of the expectile TD loss (0.7).
    :param contrastive_temperature: ``alpha`` of goal InfoNCE (0.05).
    :param lambda_sub: weight of the subgoal branch (1.0).
    :param lambda_stitch: weight of the ``"stitch"`` term (1.0; used only when ``losses`` names it).
    :param target_tau: soft-update rate of the target head (0.005).
    :param lr: AdamW learning rate.
    :param weight_decay: AdamW weight decay.
    :param prototype_momentum: EMA momentum of the goal prototypes.
    :param losses: enabled terms, a subset of :data:`LOSS_TERMS` or a key of :data:`ABLATIONS`;
        ``None`` enables every term of :data:`PAPER_TERMS` the head supports.
    :param head: ``"field"`` (the Progress Field), ``"scalar"`` (direct scalar prediction) or
        ``"readout"`` (MLP readout on the projection).
    :param capacity: buffer size in stored steps.
    :param observation_dim: size of stored observation vectors (what an encoder reads); ``None``: the
        stored rows are the features themselves, ``feature_dim`` values each (checked at ``add``).
    :param action_dim: store actions of this size with every step (0: none), for imitation from the buffer.
    :param failure_targets: how failed trajectories train toward their own terminal, one of
        :data:`FAILURE_TARGETS` (``"terminal"``: the paper).
    :param success_targets: whether eq. pf_step is exact or an upper bound for successes, one of
        :data:`SUCCESS_TARGETS` (``"terminal"``: the paper).
    :param device: torch device of the head.
    :param seed: seeds the head initialisation and tuple sampling.
    """

    def __init__(
        self,
        feature_dim: int,
        chunk_size: int = 1,
        embed_dim: int = 32,
        hidden_dim: int = 512,
        n_blocks: int = 2,
        expectile: float = 0.7,
        contrastive_temperature: float = 0.05,
        lambda_sub: float = 1.0,
        lambda_stitch: float = 1.0,
        target_tau: float = 0.005,
        lr: float = 3e-4,
        weight_decay: float = 1e-2,
        prototype_momentum: float = 0.95,
        losses: Sequence[str] | str | None = None,
        head: str = "field",
        capacity: int = 1_000_000,
        observation_dim: int | None = None,
        action_dim: int = 0,
        failure_targets: str = "terminal",
        success_targets: str = "terminal",
        device: torch.device | str = "cpu",
        seed: int = 0,
    ):
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be a positive number of stored steps per chunk, got {chunk_size}")
        if feature_dim <= 0:
            raise ValueError(f"feature_dim must be positive, got {feature_dim}")
        if head not in HEADS:
            raise ValueError(f"unknown progress head {head!r}; choose one of {sorted(HEADS)}")
        if not 0.0 < expectile < 1.0:
            raise ValueError(f"expectile must be in (0, 1), got {expectile}")
        _check_failure_targets(failure_targets)
        if success_targets not in SUCCESS_TARGETS:
            raise ValueError(f"success_targets must be one of {SUCCESS_TARGETS}, got {success_targets!r}")
        supports_contrastive = HEADS[head].supports_contrastive
        self.config = ProgressFieldConfig(
            feature_dim=int(feature_dim),
            chunk_size=int(chunk_size),
            embed_dim=embed_dim,
            hidden_dim=hidden_dim,
            n_blocks=n_blocks,
            expectile=expectile,
            contrastive_temperature=contrastive_temperature,
            lambda_sub=lambda_sub,
            lambda_stitch=lambda_stitch,
            target_tau=target_tau,
            lr=lr,
            weight_decay=weight_decay,
            prototype_momentum=prototype_momentum,
            losses=_resolve_losses(losses, supports_contrastive),
            head=head,
            capacity=capacity,
            observation_dim=observation_dim,
            action_dim=action_dim,
            failure_targets=failure_targets,
            success_targets=success_targets,
            seed=seed,
        )
        self.device = torch.device(device)
        self.head = _build_head(self.config).to(self.device)
        self.target_head = copy.deepcopy(self.head).requires_grad_(False)
        # fused: one kernel per step for all parameters (torch picks per-tensor loops on CPU otherwise)
        self.optimizer = torch.optim.AdamW(self.head.parameters(), lr=lr, weight_decay=weight_decay, fused=True)
        self.prototypes = GoalPrototypes(self.head_embed_dim, prototype_momentum, device=self.device)
        self.buffer: TrajectoryBuffer | None = None
        if observation_dim is not None:
            self.buffer = TrajectoryBuffer(observation_dim, capacity, chunk_size, action_dim)
        self.rng = np.random.default_rng(seed)
        self.num_updates = 0

    # ---------------------------------------------------------------- properties
    @property
    def chunk_size(self) -> int:
        return self.config.chunk_size

    @property
    def feature_dim(self) -> int:
        return self.config.feature_dim

    @property
    def losses(self) -> tuple[str, ...]:
        return self.config.losses

    @property
    def head_embed_dim(self) -> int:
        """Size of the embeddings prototypes live in (features themselves for the scalar head)."""
        return self.config.feature_dim if self.config.head == "scalar" else self.config.embed_dim

    @property
    def tasks(self) -> list[TaskKey]:
        return [] if self.buffer is None else list(self.buffer.tasks)

    # ---------------------------------------------------------------------- data
    def set_failure_targets(self, failure_targets: str) -> None:
        """Change how failed trajectories train toward their own terminal (:data:`FAILURE_TARGETS`) from now on,
        e.g. on a field a pretraining run built (its weights and buffer are kept)."""
        _check_failure_targets(failure_targets)
        self.config.failure_targets = failure_targets

    def add(self, trajectory: Trajectory) -> None:
        """Store a trajectory for training (its terminal is its goal ``o_g``).

        Without ``observation_dim`` (no encoder between the stored rows and the head) the rows
        are the features, so they must have ``feature_dim`` values: checked here, at the door,
        rather than at the first ``update`` (by which time the buffer would hold the wrong size).
        """
        if self.buffer is None:
            if trajectory.feature_dim != self.config.feature_dim:
                rows, features = trajectory.feature_dim, self.config.feature_dim
                raise ValueError(
                    f"trajectory rows have {rows} values but the field reads {features} features; pass rows of "
                    f"{features} values, or build the field with observation_dim={rows} and give update() / "
                    f"advantage() an encoder that maps them to {features} features"
                )
            self.buffer = TrajectoryBuffer(trajectory.feature_dim, self.config.capacity, self.config.chunk_size)
            self.config.observation_dim = trajectory.feature_dim
        self.buffer.add(trajectory)

    def add_trajectory(self, observations: np.ndarray, success: bool, task: TaskKey = 0, **kwargs) -> None:
        """Store ``observations`` ``(T + 1, D)`` of one episode; see :class:`~pfrl_gym.data.Trajectory`."""
        self.add(Trajectory(observations, success=success, task=task, **kwargs))

    def task_index(self, task: TaskKey) -> int:
        if self.buffer is None:
            raise ValueError(f"task {task!r} is unknown: the field has no data yet (add trajectories first)")
        return self.buffer.task_index(task)

    def hold_out_tasks(self, tasks: Sequence[TaskKey]) -> int:
        """Remove ``tasks``' trajectories from a field that has not trained yet; returns how many went.

        The held-out protocol of the paper's transfer experiment (issue #19): the field learns from
        the other tasks' data, and a held-out task enters only online, its prototype set from its
        first successful rollouts (:class:`~pfrl_gym.progress.GoalPrototypes`), so until then its
        failures have no goal. A field that has trained has already seen the tasks, so this raises
        for it, as it does for a task the buffer never held (a misspelt name).
        """
        if self.num_updates > 0:
            raise ValueError(
                f"the field has trained ({self.num_updates} updates), so it has already learnt from {list(tasks)}; "
                "hold tasks out of a field before its first update (a BC start, or a new field)"
            )
        known = self.tasks
        unknown = [task for task in tasks if task not in known]
        if unknown:
            raise ValueError(f"cannot hold out {unknown}: the field's data holds the tasks {known}")
        return self.buffer.remove_tasks(tasks) if self.buffer is not None else 0

    def to_decision_level(self, stride: int) -> None:
        """Re-express stored step-level data as one row per executed chunk (``chunk_size`` becomes 1).

        Offline demonstrations are stored per env step with ``chunk_size = H``; online
        rollouts on a chunked env have one observation per decision. Keeping rows
        ``0, H, 2H, ...`` and the terminal of each stored trajectory turns the former into
        the latter. Distances stay counted in chunks (``d = (g - t) / H`` before, ``g' - t'``
        after), so the learned head keeps its meaning. Stored actions are dropped.
        """
        if stride <= 0:
            raise ValueError(f"stride must be a positive number of stored steps per chunk, got {stride}")
        old, self.config.chunk_size, self.config.action_dim = self.buffer, 1, 0
        if old is None:
            return
        self.buffer = TrajectoryBuffer(old.feature_dim, self.config.capacity, chunk_size=1)
        for task in old.tasks:
            self.buffer.task_index(task)
        for observations, success, task in old.trajectories():
            self.buffer.add(Trajectory(observations[decision_rows(len(observations), stride)], success, task))

    # ------------------------------------------------------------------ features
    def _features(self, observations: np.ndarray | torch.Tensor, encoder: Encoder | None) -> torch.Tensor:
        """Observation vectors -> features ``h`` on the head's device, checked for shape and finiteness."""
        obs = torch.as_tensor(observations, dtype=torch.float32, device=self.device)
        if obs.ndim == 1:
            obs = obs[None]
        if encoder is None:
            features = obs
        else:
            with torch.no_grad():
                features = encoder(obs).to(self.device, torch.float32)
        if features.ndim != 2 or features.shape[1] != self.feature_dim:
            source = "observations" if encoder is None else "encoder outputs"
            raise ValueError(
                f"{source} have shape {tuple(features.shape)}, but this field reads features of dimension "
                f"{self.feature_dim}; pass feature_dim={features.shape[-1]} to ProgressField or the matching encoder"
            )
        if not torch.isfinite(features).all():
            check_finite(features.detach().cpu().numpy(), "progress-field features")
        return features.detach()

    # ---------------------------------------------------------------- training
    def sample(self, batch_size: int = 256) -> TupleBatch:
        """Draw training tuples ``(t, t+, u, g)`` from the buffer (see :class:`~pfrl_gym.data.TupleBatch`)."""
        if self.buffer is None or len(self.buffer) == 0:
            raise ValueError("the progress field's buffer is empty: call add_trajectory before update() or sample()")
        return self.buffer.sample(batch_size, self.rng)

    def update(
        self, batch_size: int = 256, encoder: Encoder | None = None, batch: TupleBatch | None = None
    ) -> dict[str, float]:
        """One AdamW step on ``L_PF`` (eq. pf_loss), then the target soft update and prototype EMA.

        :param batch: tuples to train on (from :meth:`sample`); drawn here when ``None``.
        :return: the loss terms and value statistics as floats.
        """
        batch = self.sample(batch_size) if batch is None else batch
        batch_size = len(batch.t)
        # many samples share a terminal: embed each distinct goal once
        goal_rows, first, goal_of_sample = np.unique(batch.g, return_index=True, return_inverse=True)
        # "stitch": one goal per sample from anywhere in the buffer (drawn, so the RNG moves, only with it)
        stitch = "stitch" in self.config.losses
        stitch_rows = self.buffer.sample_rows(batch_size, self.rng) if stitch else np.zeros(0, dtype=np.int64)
        rows = np.concatenate([batch.t, batch.t_next, batch.u, goal_rows, stitch_rows])
        h_t, h_next, h_u, h_goals, h_stitch = self._features(self.buffer.observations[rows], encoder).split(
            [batch_size, batch_size, batch_size, len(goal_rows), len(stitch_rows)]
        )
        goals = _Goals(
            of_sample=torch.as_tensor(goal_of_sample, device=self.device),
            success=torch.as_tensor(batch.success[first], device=self.device),
            task=torch.as_tensor(batch.task[first], device=self.device),
        )
        loss, metrics, target_goals = self._loss(batch, h_t, h_next, h_u, h_goals, goals, stitch_rows, h_stitch)
        self.optimizer.zero_grad(set_to_none=True)
        loss.backward()
        self.optimizer.step()
        self._soft_update_target()
        metrics["prototypes_updated"] = float(self.prototypes.update(target_goals, goals.task, goals.success))
        self.num_updates += 1
        return metrics

    def _loss(
        self,
        batch: TupleBatch,
        h_t: torch.Tensor,
        h_next: torch.Tensor,
        h_u: torch.Tensor,
        h_goals: torch.Tensor,
        goals: _Goals,
        stitch_rows: np.ndarray | None = None,
        h_stitch: torch.Tensor | None = None,
    ) -> tuple[torch.Tensor, dict[str, float], torch.Tensor]:
        """``L_PF`` (eq. pf_loss) on one batch; ``h_goals`` holds each distinct terminal once.

        ``stitch_rows`` / ``h_stitch``: the buffer rows and features of the ``"stitch"`` term's
        goals, one per sample (needed when ``losses`` names it).
        """
        cfg, device = self.config, self.device
        n = len(h_t)
        z_t, z_u, z_goals = self.head.embed(torch.cat([h_t, h_u, h_goals])).split([n, n, len(h_goals)])
        z_g = z_goals[goals.of_sample]
        with torch.no_grad():
            zbar_next, zbar_u, zbar_goals = self.target_head.embed(torch.cat([h_next, h_u, h_goals])).split(
                [n, n, len(h_goals)]
            )
            target_next_g = self.target_head.score(zbar_next, zbar_goals[goals.of_sample])
            target_next_u = self.target_head.score(zbar_next, zbar_u)
        value_g = self.head.score(z_t, z_g)
        reached_g = torch.as_tensor(batch.next_is_goal, device=device)
        d_g = torch.as_tensor(batch.chunks_to_goal, device=device)
        success = torch.as_tensor(batch.success, device=device)
        # samples whose own-terminal TD / step terms count (all, or successes only: FAILURE_TARGETS)
        targeted = success if cfg.failure_targets == "none" else None
        # samples whose chunk count only bounds the distance (FAILURE_TARGETS / SUCCESS_TARGETS "upper")
        upper_only = (success & (cfg.success_targets == "upper")) | (~success & (cfg.failure_targets == "upper"))
        terms: dict[str, torch.Tensor] = {}
        if "td" in cfg.losses:
            terms["td_loss"] = expectile_td_loss(value_g, target_next_g, reached_g, cfg.expectile, targeted)
        if "step" in cfg.losses:
            terms["step_loss"] = step_calibration_loss(value_g, d_g, targeted, upper_only)
        if "con" in cfg.losses:
            terms["con_loss"] = goal_contrastive_loss(z_goals, goals.success, goals.task, cfg.contrastive_temperature)
        if "sub" in cfg.losses and batch.has_subgoal.any():
            has_u = torch.as_tensor(batch.has_subgoal, device=device)
            if targeted is not None:
                has_u = has_u & targeted
            value_u = self.head.score(z_t, z_u)
            d_u = torch.as_tensor(batch.chunks_to_subgoal, device=device)
            never = torch.zeros_like(has_u)  # u > t+ always: the chunk never lands on the subgoal
            if "td" in cfg.losses:
                terms["sub_td_loss"] = cfg.lambda_sub * expectile_td_loss(
                    value_u, target_next_u, never, cfg.expectile, has_u
                )
            if "step" in cfg.losses:
                terms["sub_step_loss"] = cfg.lambda_sub * step_calibration_loss(value_u, d_u, has_u, upper_only)
        if "stitch" in cfg.losses:
            terms["stitch_td_loss"] = self._stitch_loss(batch, z_t, zbar_next, h_stitch, stitch_rows)
        total = torch.stack(list(terms.values())).sum()
        with torch.no_grad():
            residual = td_residual(value_g, target_next_g, reached_g)
            metrics = {name: float(value) for name, value in terms.items()}
            metrics.update(
                total_loss=float(total),
                value_mean=float(value_g.mean()),
                value_min=float(value_g.min()),
                value_max=float(value_g.max()),
                td_positive_fraction=float((residual > 0).float().mean()),
                step_error=float((value_g + d_g).abs().mean()),
            )
        return total, metrics, zbar_goals

    def _stitch_loss(
        self,
        batch: TupleBatch,
        z_t: torch.Tensor,
        zbar_next: torch.Tensor,
        h_goals: torch.Tensor,
        goal_rows: np.ndarray,
    ) -> torch.Tensor:
        """``lambda_stitch`` x eq. pf_td toward goals ``o_r`` drawn from any stored trajectory.

        ``z_t`` and ``zbar_next`` are the goal branch's online and target embeddings of
        ``o_t`` and ``o_{t+}``; only the drawn goals are embedded here. The bootstrap is exactly
        0 where the chunk lands on ``o_r`` (``t+ == r``); elsewhere the -1 per chunk pushes
        apart states that no stored path joins, and the expectile's optimism carries the
        shortest joins through the target head, so distances stitch across episodes (HILP's
        goal sampling, on the Progress Field's undiscounted TD).
        """
        z_r = self.head.embed(h_goals)
        with torch.no_grad():
            target_next = self.target_head.score(zbar_next, self.target_head.embed(h_goals))
        reached = torch.as_tensor(batch.t_next == goal_rows, device=self.device)
        value = self.head.score(z_t, z_r)
        return self.config.lambda_stitch * expectile_td_loss(value, target_next, reached, self.config.expectile)

    @torch.no_grad()
    def _soft_update_target(self) -> None:
        """``theta_bar <- theta_bar + tau (theta - theta_bar)`` for all parameters in one foreach call."""
        torch._foreach_lerp_(list(self.target_head.parameters()), list(self.head.parameters()), self.config.target_tau)

    # ------------------------------------------------------------------ values
    @torch.no_grad()
    def value(
        self,
        observations: np.ndarray,
        goal_observations: np.ndarray,
        encoder: Encoder | None = None,
        target: bool = False,
    ) -> np.ndarray:
        """``V(o, o_g) = -||Phi(h) - Phi(h_g)||`` (eq. progress_value), numpy in and out.

        ``goal_observations`` is ``(N, D)`` or one ``(D,)`` goal for every observation.
        ``target=True`` reads the target head (the one advantages use).
        """
        head = self.target_head if target else self.head
        features = self._features(observations, encoder)
        goal_features = self._features(goal_observations, encoder)
        return head.score(head.embed(features), head.embed(goal_features)).cpu().numpy()

    def prototype_ready(self, task: TaskKey) -> bool:
        """Whether ``task`` has a goal prototype (at least one successful terminal seen in an update)."""
        return self.buffer is not None and task in self.buffer.tasks and self.prototypes.ready(self.task_index(task))

    @torch.no_grad()
    def prototype_values(
        self, observations: np.ndarray, tasks: Sequence[TaskKey], encoder: Encoder | None = None
    ) -> np.ndarray:
        """``V_bar(o, prototype of o's task)`` per row (target head, eq. progress_value), ``(N,)``.

        The value every observation has toward its task's goal whatever the rollout's outcome, as a
        rollout sees it while it runs; NaN for a task without a prototype yet (or unknown to the field).
        """
        values = np.full(len(tasks), np.nan, dtype=np.float32)
        rows = [i for i, task in enumerate(tasks) if self.prototype_ready(task)]
        if not rows:
            return values
        z = self.target_head.embed(self._features(np.asarray(observations)[rows], encoder))
        goals = torch.stack([self.prototypes.get(self.task_index(tasks[i])) for i in rows])
        values[rows] = self.target_head.score(z, goals).cpu().numpy()
        return values

    def _advantage_goals(
        self, terminal_embeddings: torch.Tensor, task: Sequence[int], success: Sequence[bool]
    ) -> tuple[torch.Tensor, torch.Tensor]:
        """Goal embedding of each trajectory for eq. progress_advantage, and whether it has one.

        Successes use their own terminal; failures their task's prototype (none yet: not valid).
        """
        goals = terminal_embeddings.clone()
        valid = torch.ones(len(goals), dtype=torch.bool, device=self.device)
        for i, (k, ok) in enumerate(zip(task, success, strict=True)):
            if not ok:
                prototype = self.prototypes.get(int(k))
                valid[i] = prototype is not None
                if prototype is not None:
                    goals[i] = prototype
        return goals, valid

    @torch.no_grad()
    def trajectory_values(
        self,
        trajectories: Sequence[Trajectory],
        encoder: Encoder | None = None,
        groups: Sequence[int] | None = None,
    ) -> list[np.ndarray | None]:
        """``V_bar(o_t, o_g)`` for ``t = 0 .. T`` of each trajectory (target head), in one forward.

        The goal is the trajectory's own terminal for successes and its task prototype
        for failures (eq. progress_advantage). A failure whose task has no prototype yet
        gets ``None``.

        :param groups: a group index per trajectory, where the trajectories of a group share their
            initial state (GRPO groups). Given, a failure whose group holds successes is scored toward
            the mean embedding of those successes' terminals: the prototype rule (an average of
            successful terminal embeddings) restricted to the failure's own start, whose goal is the
            one it missed, rather than the task's average over every start. Failures of groups
            without a success keep the task prototype.
        """
        if not trajectories:
            return []
        lengths = [len(tr.observations) for tr in trajectories]
        features = self._features(np.concatenate([tr.observations for tr in trajectories]), encoder)
        per_trajectory = self.target_head.embed(features).split(lengths)
        tasks = [self.task_index(tr.task) if self.buffer is not None else -1 for tr in trajectories]
        terminals = torch.stack([z[-1] for z in per_trajectory])
        successes = [tr.success for tr in trajectories]
        goals, valid = self._advantage_goals(terminals, tasks, successes)
        if groups is not None:
            _use_group_goals(goals, valid, terminals, successes, groups)
        values: list[np.ndarray | None] = []
        for trajectory, z, goal, ok in zip(trajectories, per_trajectory, goals, valid.tolist(), strict=True):
            if not ok:
                values.append(None)
                continue
            trajectory_value = self.target_head.score(z, goal)
            if trajectory.success:
                trajectory_value[-1] = 0.0  # V_bar(o_g, o_g) = 0 by definition, whatever the head
            values.append(trajectory_value.cpu().numpy())
        return values

    def advantages(
        self, trajectories: Sequence[Trajectory], encoder: Encoder | None = None, stride: int | None = None
    ) -> list[np.ndarray]:
        """``A_prog_t = -1 + V_bar(o_{t+}, o_g) - V_bar(o_t, o_g)`` for every ``t = 0 .. T-1`` (eq. progress_advantage).

        :param stride: rows of the given sequences per chunk, so ``t+ = min(t + stride, T)``.
            The default, ``chunk_size``, treats every stored step as a possible chunk start;
            ``stride=1`` scores sequences that hold one row per executed chunk (e.g. the
            policy features cached at each decision step of a rollout).

        Goals as in :meth:`trajectory_values`; a failure without a task prototype gets zeros.
        """
        stride = self.chunk_size if stride is None else int(stride)
        values = self.trajectory_values(trajectories, encoder)
        return advantages_from_values(values, [t.num_steps for t in trajectories], stride)

    def advantage(
        self,
        observations: np.ndarray,
        task: TaskKey = 0,
        success: bool = True,
        encoder: Encoder | None = None,
        stride: int | None = None,
    ) -> np.ndarray:
        """The progress advantage of one trajectory: ``(T,)``, see :meth:`advantages`."""
        return self.advantages([Trajectory(observations, success=success, task=task)], encoder, stride)[0]

    @torch.no_grad()
    def batch_advantages(self, batch: TupleBatch, encoder: Encoder | None = None) -> torch.Tensor:
        """``A_prog`` of the ``(t, t+, g)`` transitions of a sampled batch, on the field's device.

        Same goals as :meth:`advantages` (own terminal for successes, prototype for
        failures, 0 where a failure's task has no prototype yet).
        """
        goal_rows, first, goal_of_sample = np.unique(batch.g, return_index=True, return_inverse=True)
        rows = np.concatenate([batch.t, batch.t_next, goal_rows])
        z_t, z_next, z_goals = self.target_head.embed(self._features(self.buffer.observations[rows], encoder)).split(
            [len(batch.t), len(batch.t), len(goal_rows)]
        )
        goals, valid = self._advantage_goals(z_goals, batch.task[first].tolist(), batch.success[first].tolist())
        goal_of_sample = torch.as_tensor(goal_of_sample, device=self.device)
        goal = goals[goal_of_sample]
        value_next = self.target_head.score(z_next, goal)
        reached = torch.as_tensor(batch.next_is_goal & batch.success, device=self.device)
        value_next = torch.where(reached, torch.zeros_like(value_next), value_next)
        advantage = -1.0 + value_next - self.target_head.score(z_t, goal)
        return torch.where(valid[goal_of_sample], advantage, torch.zeros_like(advantage))

    # ------------------------------------------------------------- persistence
    def to(self, device: torch.device | str) -> ProgressField:
        self.device = torch.device(device)
        self.head.to(self.device)
        self.target_head.to(self.device)
        self.prototypes.to(self.device)
        for state in self.optimizer.state.values():
            for key, value in state.items():
                if torch.is_tensor(value) and key != "step":
                    state[key] = value.to(self.device)
        return self

    def state_dict(self, include_buffer: bool = True) -> dict:
        buffer_state = None
        if include_buffer and self.buffer is not None:
            buffer_state = {
                key: torch.from_numpy(value) if isinstance(value, np.ndarray) else value
                for key, value in self.buffer.state_dict().items()
            }
        return {
            "format": "pfrl_gym.ProgressField/1",
            "config": {**asdict(self.config), "losses": list(self.config.losses)},
            "head": self.head.state_dict(),
            "target_head": self.target_head.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "prototypes": self.prototypes.state_dict(),
            "tasks": self.tasks,
            "buffer": buffer_state,
            "rng": _rng_state_to_strings(self.rng),
            "num_updates": self.num_updates,
        }

    def save(self, path: str | os.PathLike, include_buffer: bool = True) -> None:
        """Write everything (head, target, optimiser, prototypes, buffer, RNG) atomically to ``path``."""
        path = Path(path)
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_name(path.name + ".tmp")
        torch.save(self.state_dict(include_buffer), tmp)
        os.replace(tmp, path)

    def load_state_dict(self, state: dict, strict: bool = True) -> None:
        """Replace this field by the saved one in ``state`` (for owners that save via state dicts, e.g. SB3)."""
        self.__dict__.update(ProgressField.from_state_dict(state, device=self.device).__dict__)

    @classmethod
    def from_state_dict(cls, state: dict, device: torch.device | str = "cpu") -> ProgressField:
        if not isinstance(state, dict) or state.get("format") != "pfrl_gym.ProgressField/1":
            raise ValueError("not a pfrl_gym ProgressField checkpoint (missing or unknown 'format' entry)")
        config = dict(state["config"])
        field = cls(**config, device=device)
        field.head.load_state_dict(state["head"])
        field.target_head.load_state_dict(state["target_head"])
        field.optimizer.load_state_dict(state["optimizer"])
        for group in field.optimizer.param_groups:  # checkpoints of older versions saved foreach / no fused
            group["foreach"], group["fused"] = None, True
        field.prototypes.load_state_dict(state["prototypes"])
        if state["buffer"] is not None:
            buffer_state = {k: v.numpy() if torch.is_tensor(v) else v for k, v in state["buffer"].items()}
            field.buffer = TrajectoryBuffer.from_state_dict(buffer_state)
        elif state["tasks"]:
            field.buffer = TrajectoryBuffer(config["observation_dim"], config["capacity"], config["chunk_size"])
            for task in state["tasks"]:
                field.buffer.task_index(task)
        field.rng = _rng_from_strings(state["rng"])
        field.num_updates = int(state["num_updates"])
        return field

    @classmethod
    def load(cls, path: str | os.PathLike, device: torch.device | str = "cpu") -> ProgressField:
        """Load a field saved by :meth:`save` (``torch.load(weights_only=True)``: no code runs from the file)."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no progress-field checkpoint at {path}")
        try:
            state = torch.load(path, map_location="cpu", weights_only=True)
        except Exception as error:  # torch raises several types for truncated or foreign files
            # torch's own message advises weights_only=False, which would run code from the file: not passed on
            reason = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
            if "weights_only" in str(error):
                reason = "not a file that ProgressField.save wrote"
            raise ValueError(
                f"{path} is not a readable progress-field checkpoint ({reason}); re-save the field or retrain it"
            ) from None
        try:
            return cls.from_state_dict(state, device=device)
        except (KeyError, TypeError, ValueError, RuntimeError) as error:
            raise ValueError(f"{path} holds no complete progress field ({type(error).__name__}: {error})") from None


# ---------------------------------------------------------------------- helpers
def _use_group_goals(
    goals: torch.Tensor, valid: torch.Tensor, terminals: torch.Tensor, successes: Sequence[bool], groups: Sequence[int]
) -> None:
    """In place: each failure of a group with successes takes the mean of their terminal embeddings as goal."""
    groups = np.asarray(groups)
    if len(groups) != len(successes):
        raise ValueError(f"{len(successes)} trajectories but {len(groups)} group indices")
    success = np.asarray(successes, dtype=bool)
    for group in np.unique(groups[success]):
        members = groups == group
        failed = np.flatnonzero(members & ~success)
        if len(failed):
            failed_rows = torch.as_tensor(failed, device=goals.device)
            reached = torch.as_tensor(np.flatnonzero(members & success), device=goals.device)
            goals[failed_rows] = terminals[reached].mean(dim=0)
            valid[failed_rows] = True


def advantages_from_values(
    values: Sequence[np.ndarray | None], num_steps: Sequence[int], stride: int, horizon: int = 1
) -> list[np.ndarray]:
    """eq. progress_advantage from :meth:`ProgressField.trajectory_values` output, without another forward.

    ``A_t = -1 + V_bar[min(t + stride, T)] - V_bar[t]`` for ``t = 0 .. T-1``; a trajectory
    whose values are ``None`` (a failure without a task prototype) gets ``T`` zeros.
    Callers that need both the values (e.g. for VOC) and the advantages embed once.

    :param horizon: chunks ``k`` the progress is measured over (1: eq. progress_advantage). With
        ``k > 1``, ``A_t = -1 + (V_bar[t+] - V_bar[t]) / n`` where ``t+ = min(t + k * stride, T)``
        and ``n = max(1, (t+ - t) / stride)`` chunks: the n-step progress advantage, per chunk. It
        keeps the per-chunk scale (the step cost stays -1 a chunk) while the values' own error
        enters divided by ``n``: the field's values are ordered well along a rollout but jitter
        from chunk to chunk (``benchmarks/progress_signal.md``).
    """
    if horizon < 1:
        raise ValueError(f"horizon must be a positive number of chunks, got {horizon}")
    results = []
    for trajectory_values, steps in zip(values, num_steps, strict=True):
        if trajectory_values is None:
            results.append(np.zeros(steps, dtype=np.float32))
            continue
        t = np.arange(steps)
        ahead = np.minimum(t + horizon * stride, steps)
        chunks = np.maximum(1.0, (ahead - t) / stride) if horizon > 1 else 1.0
        progress = (trajectory_values[ahead] - trajectory_values[t]) / chunks
        results.append((-1.0 + progress).astype(np.float32))
    return results


def _check_failure_targets(failure_targets: str) -> None:
    if failure_targets not in FAILURE_TARGETS:
        raise ValueError(f"failure_targets must be one of {FAILURE_TARGETS}, got {failure_targets!r}")


def _resolve_losses(losses: Sequence[str] | str | None, supports_contrastive: bool) -> tuple[str, ...]:
    if losses is None:
        return tuple(t for t in PAPER_TERMS if supports_contrastive or t != "con")
    if isinstance(losses, str):
        if losses not in ABLATIONS:
            raise ValueError(f"unknown loss preset {losses!r}; choose one of {sorted(ABLATIONS)} or a tuple of terms")
        losses = ABLATIONS[losses]
    unknown = [term for term in losses if term not in LOSS_TERMS]
    if unknown:
        raise ValueError(f"unknown progress-field loss term(s) {unknown}; valid terms are {LOSS_TERMS}")
    if "con" in losses and not supports_contrastive:
        raise ValueError("the direct scalar head has no embedding to contrast: drop 'con' from losses")
    if "td" not in losses and "step" not in losses:
        raise ValueError(f"losses {tuple(losses)} train no value: enable 'td' and/or 'step'")
    return tuple(term for term in LOSS_TERMS if term in losses)


def _build_head(config: ProgressFieldConfig) -> ValueHead:
    generator_state = torch.random.get_rng_state()
    torch.manual_seed(config.seed)
    try:
        if config.head == "scalar":
            return DirectScalarHead(config.feature_dim, config.hidden_dim, config.n_blocks)
        return HEADS[config.head](config.feature_dim, config.embed_dim, config.hidden_dim, config.n_blocks)
    finally:
        torch.random.set_rng_state(generator_state)


def _rng_state_to_strings(rng: np.random.Generator) -> dict:
    """numpy's 128-bit PCG state as strings (safe for ``weights_only`` loading)."""
    state = rng.bit_generator.state
    return {
        "bit_generator": state["bit_generator"],
        "state": str(state["state"]["state"]),
        "inc": str(state["state"]["inc"]),
        "has_uint32": int(state["has_uint32"]),
        "uinteger": int(state["uinteger"]),
    }


def _rng_from_strings(saved: dict) -> np.random.Generator:
    rng = np.random.default_rng()
    rng.bit_generator.state = {
        "bit_generator": saved["bit_generator"],
        "state": {"state": int(saved["state"]), "inc": int(saved["inc"])},
        "has_uint32": saved["has_uint32"],
        "uinteger": saved["uinteger"],
    }
    return rng
