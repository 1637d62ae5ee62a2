"""Trajectory storage and vectorised Progress-Field tuple sampling.

All trajectories live in one preallocated ``(capacity, D)`` float32 array
(about ``4 * D`` bytes per stored step); per-trajectory offsets, lengths,
outcomes and task ids sit in small side arrays. Trajectories are kept
contiguous and evicted oldest-first (FIFO by trajectory) when space runs out.

Sampling follows METHOD.md "Training tuples": ``t`` uniform over all stored
transitions, ``t+ = min(t + H, g)``, ``g = T`` (the terminal, for successes and
failures alike), and a subgoal ``u`` uniform in ``t+ < u < g`` where one exists.
Each draw is a handful of numpy calls on the whole batch (``searchsorted`` over a
cumulative count of transitions), so its cost does not grow with the buffer.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Literal

import numpy as np

from pfrl_gym.data.trajectory import TaskKey, Trajectory, check_finite

__all__ = ["SAMPLE_UNITS", "SampleUnit", "TrajectoryBuffer", "TupleBatch", "step_chunks"]

SampleUnit = Literal["transition", "trajectory"]
#: what :meth:`TrajectoryBuffer.sample` draws uniformly over
SAMPLE_UNITS: tuple[str, ...] = ("transition", "trajectory")


@dataclass
class TupleBatch:
    """Storage indices (rows of :attr:`TrajectoryBuffer.observations`) and labels of one sampled batch.

    :param t: current step ``o_t``.
    :param t_next: ``o_{t+}`` after one chunk.
    :param u: auxiliary subgoal ``o_u`` (only meaningful where ``has_subgoal``).
    :param g: terminal ``o_g`` of the same trajectory.
    :param chunks_to_goal: ``d(t, g) = (g - t) / H``.
    :param chunks_to_subgoal: ``d(t, u) = (u - t) / H``.
    :param next_is_goal: ``t+ == g`` (the bootstrap target is then exactly 0).
    :param has_subgoal: a ``u`` with ``t+ < u < g`` exists.
    :param success: outcome of each sample's trajectory.
    :param task: integer task index of each sample (see :attr:`TrajectoryBuffer.tasks`).
    """

    t: np.ndarray
    t_next: np.ndarray
    u: np.ndarray
    g: np.ndarray
    chunks_to_goal: np.ndarray
    chunks_to_subgoal: np.ndarray
    next_is_goal: np.ndarray
    has_subgoal: np.ndarray
    success: np.ndarray
    task: np.ndarray


def step_chunks(actions: np.ndarray, chunk_size: int) -> np.ndarray:
    """``(T, A)`` step actions -> ``(T, H * A)``: the chunk ``a_{t:t+H-1}`` starting at every step,
    the last action repeated past the end (as :meth:`TrajectoryBuffer.action_chunks`)."""
    actions = np.asarray(actions, dtype=np.float32)
    rows = np.minimum(np.arange(len(actions))[:, None] + np.arange(chunk_size), len(actions) - 1)
    return actions[rows].reshape(len(actions), chunk_size * actions.shape[1])


class TrajectoryBuffer:
    """Bounded FIFO store of trajectories with uniform transition sampling.

    :param feature_dim: ``D``, the length of every stored observation vector.
    :param capacity: maximum number of stored observation vectors (steps, terminals included).
    :param chunk_size: ``H``: stored steps per action chunk.
    :param action_dim: also store each step's action (``4 * A`` more bytes per step), for
        algorithms that imitate from this buffer (:meth:`action_chunks`); 0 stores none.
    """

    def __init__(self, feature_dim: int, capacity: int = 1_000_000, chunk_size: int = 1, action_dim: int = 0):
        if chunk_size <= 0:
            raise ValueError(f"chunk_size must be a positive number of stored steps per chunk, got {chunk_size}")
        if feature_dim <= 0:
            raise ValueError(f"feature_dim must be positive, got {feature_dim}")
        if capacity < 2:
            raise ValueError(f"capacity must hold at least one transition (2 steps), got {capacity}")
        self.feature_dim = int(feature_dim)
        self.capacity = int(capacity)
        self.chunk_size = int(chunk_size)
        self.observations = np.zeros((self.capacity, self.feature_dim), dtype=np.float32)
        self.action_dim = int(action_dim)
        self.actions = np.zeros((self.capacity if action_dim else 0, self.action_dim), dtype=np.float32)
        self.tasks: list[TaskKey] = []  # task index -> task key
        self._task_index: dict[TaskKey, int] = {}
        # FIFO of stored trajectories: (start row, number of rows, success, task index)
        self._slots: deque[tuple[int, int, bool, int]] = deque()
        self._write = 0
        self._index_cache: tuple[np.ndarray, ...] | None = None
        self.num_added = 0

    # ------------------------------------------------------------------ storage
    def __len__(self) -> int:
        """Number of stored trajectories."""
        return len(self._slots)

    @property
    def num_transitions(self) -> int:
        return sum(rows - 1 for _, rows, _, _ in self._slots)

    @property
    def num_steps(self) -> int:
        """Stored observation vectors (each transition plus each trajectory's terminal)."""
        return sum(rows for _, rows, _, _ in self._slots)

    def task_index(self, task: TaskKey) -> int:
        """Integer index of ``task``, registering it on first sight."""
        if task not in self._task_index:
            self._task_index[task] = len(self.tasks)
            self.tasks.append(task)
        return self._task_index[task]

    def add(self, trajectory: Trajectory) -> None:
        """Store a trajectory, evicting the oldest ones if needed."""
        observations = trajectory.observations
        if observations.shape[1] != self.feature_dim:
            raise ValueError(
                f"trajectory observations have dimension {observations.shape[1]}, but this buffer stores "
                f"vectors of dimension {self.feature_dim}; flatten observations the same way for every trajectory"
            )
        check_finite(observations, "trajectory observations")
        rows = len(observations)
        if self.action_dim and (trajectory.actions is None or trajectory.actions.shape[1:] != (self.action_dim,)):
            got = None if trajectory.actions is None else trajectory.actions.shape
            raise ValueError(
                f"this buffer stores actions of dimension {self.action_dim}; the trajectory has actions {got}"
            )
        if rows > self.capacity:
            raise ValueError(f"a trajectory of {rows} steps does not fit a buffer of capacity {self.capacity}")
        start = self._write if self._write + rows <= self.capacity else 0
        while self._slots and self._overlaps(self._slots[0], start, rows):
            self._slots.popleft()
        self.observations[start : start + rows] = observations
        if self.action_dim:
            check_finite(trajectory.actions, "trajectory actions")
            self.actions[start : start + rows - 1] = trajectory.actions
        self._slots.append((start, rows, trajectory.success, self.task_index(trajectory.task)))
        self._write = start + rows
        self._index_cache = None
        self.num_added += 1

    def remove_tasks(self, tasks: Sequence[TaskKey]) -> int:
        """Forget every stored trajectory of ``tasks``; returns how many were removed.

        The task registry keeps its indices (a removed task met again gets its old index), so
        indices held elsewhere (prototypes, metrics) keep their meaning.
        """
        indices = {self._task_index[task] for task in tasks if task in self._task_index}
        kept = deque(slot for slot in self._slots if slot[3] not in indices)
        removed = len(self._slots) - len(kept)
        self._slots, self._index_cache = kept, None
        return removed

    @staticmethod
    def _overlaps(slot: tuple[int, int, bool, int], start: int, rows: int) -> bool:
        slot_start, slot_rows = slot[0], slot[1]
        return slot_start < start + rows and start < slot_start + slot_rows

    def trajectories(self) -> list[tuple[np.ndarray, bool, TaskKey]]:
        """Stored ``(observations, success, task)`` in insertion order (views, not copies)."""
        return [(self.observations[s : s + n], ok, self.tasks[k]) for s, n, ok, k in self._slots]

    # ----------------------------------------------------------------- sampling
    def _index(self) -> tuple[np.ndarray, ...]:
        if self._index_cache is None:
            slots = np.array([(s, n, ok, k) for s, n, ok, k in self._slots], dtype=np.int64).reshape(-1, 4)
            transitions = slots[:, 1] - 1
            self._index_cache = (
                slots[:, 0],
                transitions,
                np.cumsum(transitions),
                slots[:, 2].astype(bool),
                slots[:, 3],
            )
        return self._index_cache

    def sample(
        self,
        batch_size: int,
        rng: np.random.Generator,
        per: SampleUnit = "transition",
        successes_only: bool = False,
    ) -> TupleBatch:
        """Draw ``batch_size`` tuples ``(t, t+, u, g)``.

        :param per: ``"transition"``: uniform over stored transitions (every step counts once, the
            field's sampling); ``"trajectory"``: a trajectory uniformly, then a step uniformly in it
            (every episode counts once, so long episodes, typically failures that ran to the time
            limit, do not outweigh short successes).
        :param successes_only: draw from successful trajectories only.
        """
        if not self._slots:
            raise ValueError("cannot sample from an empty buffer: add trajectories first (add_trajectory)")
        if per not in SAMPLE_UNITS:
            raise ValueError(f"per must be one of {SAMPLE_UNITS}, got {per!r}")
        starts, transitions, cumulative, success, task = self._index()
        if per == "transition" and not successes_only:
            draw = rng.integers(0, cumulative[-1], size=batch_size)
            which = np.searchsorted(cumulative, draw, side="right")
            step = draw - (cumulative[which] - transitions[which])  # t within its trajectory, 0 <= t < T
        else:
            which = self._draw_trajectories(batch_size, rng, per, successes_only)
            step = (rng.random(batch_size) * transitions[which]).astype(np.int64)
        terminal = transitions[which]  # g = T
        step_next = np.minimum(step + self.chunk_size, terminal)
        # u uniform over the open interval (t+, g); absent when it is empty
        gap = terminal - step_next - 1
        has_subgoal = gap > 0
        subgoal = step_next + 1 + (rng.random(batch_size) * np.maximum(gap, 1)).astype(np.int64)
        subgoal = np.where(has_subgoal, subgoal, terminal)
        base = starts[which]
        return TupleBatch(
            t=base + step,
            t_next=base + step_next,
            u=base + subgoal,
            g=base + terminal,
            chunks_to_goal=((terminal - step) / self.chunk_size).astype(np.float32),
            chunks_to_subgoal=((subgoal - step) / self.chunk_size).astype(np.float32),
            next_is_goal=step_next == terminal,
            has_subgoal=has_subgoal,
            success=success[which],
            task=task[which],
        )

    def sample_rows(self, n: int, rng: np.random.Generator) -> np.ndarray:
        """``n`` storage rows drawn uniformly over every stored step of every trajectory, terminals included."""
        if not self._slots:
            raise ValueError("cannot sample from an empty buffer: add trajectories first (add_trajectory)")
        starts, transitions, *_ = self._index()
        rows_per_trajectory = np.cumsum(transitions + 1)
        draw = rng.integers(0, rows_per_trajectory[-1], size=n)
        which = np.searchsorted(rows_per_trajectory, draw, side="right")
        return starts[which] + draw - (rows_per_trajectory[which] - transitions[which] - 1)

    def _draw_trajectories(
        self, batch_size: int, rng: np.random.Generator, per: SampleUnit, successes_only: bool
    ) -> np.ndarray:
        """Slot indices of ``batch_size`` trajectories, drawn per trajectory or per transition."""
        _, transitions, _, success, _ = self._index()
        candidates = np.flatnonzero((transitions > 0) & (success if successes_only else True))
        if len(candidates) == 0:
            what = "successful trajectory" if successes_only else "trajectory with a transition"
            raise ValueError(f"cannot sample: the buffer holds no {what}")
        if per == "trajectory":
            return candidates[rng.integers(0, len(candidates), size=batch_size)]
        cumulative = np.cumsum(transitions[candidates])
        return candidates[np.searchsorted(cumulative, rng.integers(0, cumulative[-1], size=batch_size), side="right")]

    def action_chunks(self, batch: TupleBatch) -> np.ndarray:
        """``a_{t:t+H-1}`` of each sample, ``(B, H * A)``; a chunk running past the episode's
        last action repeats it (those steps are never executed: the chunked env stops)."""
        if not self.action_dim:
            raise ValueError("this buffer stores no actions: create it with action_dim > 0")
        rows = np.minimum(batch.t[:, None] + np.arange(self.chunk_size), batch.g[:, None] - 1)
        return self.actions[rows].reshape(len(rows), self.chunk_size * self.action_dim)

    # ------------------------------------------------------------- persistence
    def state_dict(self) -> dict:
        """Compact state (only the stored rows), loadable with ``torch.load(weights_only=True)`` once tensorised."""
        rows = [self.observations[s : s + n] for s, n, _, _ in self._slots]
        return {
            "feature_dim": self.feature_dim,
            "capacity": self.capacity,
            "chunk_size": self.chunk_size,
            "action_dim": self.action_dim,
            "tasks": list(self.tasks),
            "observations": np.concatenate(rows) if rows else np.zeros((0, self.feature_dim), np.float32),
            "actions": np.concatenate([self.actions[s : s + n - 1] for s, n, _, _ in self._slots])
            if self.action_dim and self._slots
            else np.zeros((0, self.action_dim), np.float32),
            "lengths": np.array([n for _, n, _, _ in self._slots], dtype=np.int64),
            "success": np.array([ok for _, _, ok, _ in self._slots], dtype=bool),
            "task": np.array([k for _, _, _, k in self._slots], dtype=np.int64),
            "num_added": self.num_added,
        }

    @classmethod
    def from_state_dict(cls, state: dict) -> TrajectoryBuffer:
        action_dim = int(state.get("action_dim", 0))
        buffer = cls(int(state["feature_dim"]), int(state["capacity"]), int(state["chunk_size"]), action_dim)
        for task in state["tasks"]:
            buffer.task_index(task)
        offset = action_offset = 0
        observations = np.asarray(state["observations"], dtype=np.float32)
        actions = np.asarray(state.get("actions", np.zeros((0, 0))), dtype=np.float32)
        for rows, ok, k in zip(state["lengths"], state["success"], state["task"], strict=True):
            rows = int(rows)
            trajectory_actions = actions[action_offset : action_offset + rows - 1] if action_dim else None
            buffer.add(
                Trajectory(observations[offset : offset + rows], bool(ok), buffer.tasks[int(k)], trajectory_actions)
            )
            offset += rows
            action_offset += rows - 1
        buffer.num_added = int(state["num_added"])
        return buffer
