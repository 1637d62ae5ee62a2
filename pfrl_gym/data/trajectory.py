"""One episode as the Progress Field sees it."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import numpy as np

__all__ = ["Trajectory", "check_finite", "decision_rows"]

TaskKey = int | str


def check_finite(array: np.ndarray, what: str) -> None:
    """Raise ``ValueError`` naming the first non-finite entry of ``array``."""
    finite = np.isfinite(array)
    if not finite.all():
        index = tuple(int(i) for i in np.argwhere(~finite)[0])
        raise ValueError(
            f"{what} contains NaN or inf (first at index {index}, value {array[index]}); "
            "check the env's observations or the encoder for diverging values."
        )


def decision_rows(num_rows: int, stride: int) -> np.ndarray:
    """Rows ``0, H, 2H, ...`` of a step-level sequence plus its terminal: one row per executed chunk."""
    rows = np.arange(0, num_rows, stride)
    return rows if rows[-1] == num_rows - 1 else np.append(rows, num_rows - 1)


@dataclass
class Trajectory:
    """An episode: ``T + 1`` observation vectors and its outcome.

    :param observations: ``(T + 1, D)`` float32, ``o_0 .. o_T`` (the last is the terminal).
    :param success: whether the episode reached the task's goal.
    :param task: task key (int or str); prototypes and contrastive pairs are per task.
    :param actions: optional ``(T, A)`` actions, ``a_t`` taken at ``o_t``.
    :param instruction: optional natural-language instruction.
    :param info: free-form metadata (seed, source such as ``"expert"``/``"rollout"``/``"intervention"``).
    """

    observations: np.ndarray
    success: bool
    task: TaskKey = 0
    actions: np.ndarray | None = None
    instruction: str | None = None
    info: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        try:
            self.observations = np.asarray(self.observations, dtype=np.float32)
        except (TypeError, ValueError) as error:
            raise ValueError(f"trajectory observations must be an array of numbers, (T + 1, D): {error}") from error
        if self.observations.ndim == 1:
            self.observations = self.observations[:, None]
        if self.observations.ndim != 2 or len(self.observations) < 2:
            raise ValueError(
                f"trajectory observations must have shape (T + 1, D) with T >= 1, got {self.observations.shape}"
            )
        if self.actions is not None:
            self.actions = np.asarray(self.actions, dtype=np.float32)
            if len(self.actions) != len(self.observations) - 1:
                raise ValueError(
                    f"a trajectory with {len(self.observations)} observations needs "
                    f"{len(self.observations) - 1} actions, got {len(self.actions)}"
                )
        self.success = bool(self.success)

    @property
    def num_steps(self) -> int:
        """``T``: the number of transitions."""
        return len(self.observations) - 1

    @property
    def feature_dim(self) -> int:
        return self.observations.shape[1]
