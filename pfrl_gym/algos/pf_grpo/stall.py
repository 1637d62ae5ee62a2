"""Ending stalled rollouts early with the Progress Field (PF-GRPO's ``stall_patience``).

A GRPO rollout that fails runs to its env's time limit, while a success ends at its success step, so
on a half-competent start the failures take most of an iteration's env steps, and most of a failure's
chunks come after it stopped making progress. The field sees that: ``V_bar(o_t, o_g)`` toward the
task's goal prototype (eq. progress_value, the goal the paper gives failures in eq. progress_advantage)
stops rising. :class:`ProgressStallStopper` ends a rollout once that value has not reached a new
maximum for ``patience`` decision steps. The rollout keeps its outcome (a failure: it had not
succeeded), so GRPO's trajectory rewards are unchanged wherever the rule never ends a rollout that
would still have succeeded; what changes is how many env steps an iteration costs.
``benchmarks/probes/stall_truncation.md`` measures both sides before any training.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from pfrl_gym.algos.groups import _check_positive_int
from pfrl_gym.progress.field import Encoder, ProgressField

__all__ = ["ProgressStallStopper", "check_stall_patience"]


def check_stall_patience(patience: object) -> int:
    """``patience`` as a positive int of decision steps, or a ValueError that says what it must be."""
    _check_positive_int(patience, "stall patience (decision steps)")
    return int(patience)


class ProgressStallStopper:
    """An :class:`~pfrl_gym.algos.groups.EpisodeStopper`: no new maximum of ``V_bar(o_t, prototype)`` for
    ``patience`` decision steps ends the rollout.

    A member whose task has no prototype yet is never stopped (its values are unknown).

    :param field: the Progress Field whose target head scores the observations.
    :param patience: decision steps without a new maximum before the rollout ends (``>= 1``).
    :param encoder: what the field reads rows through: ``None`` scores the policy features the
        rollout policy returned (``features="policy"``), otherwise the flattened observations are passed
        through it (``features="raw"``).
    """

    def __init__(self, field: ProgressField, patience: int, encoder: Encoder | None = None):
        self.field = field
        self.patience = check_stall_patience(patience)
        self.encoder = encoder
        self.tasks: list[str] = []
        self.best = np.zeros(0, dtype=np.float32)
        self.since_best = np.zeros(0, dtype=np.int64)

    def begin(self, tasks: Sequence[str]) -> None:
        """Start an iteration: every member's best value unknown."""
        self.tasks = list(tasks)
        self.best = np.full(len(self.tasks), -np.inf, dtype=np.float32)
        self.since_best = np.zeros(len(self.tasks), dtype=np.int64)

    def __call__(self, index: np.ndarray, features: np.ndarray | None, observations: np.ndarray) -> np.ndarray:
        rows = observations if self.encoder is not None else features
        if rows is None:
            raise ValueError(
                "ProgressStallStopper scores policy features, but the rollout policy returned none; "
                "return features from policy_fn or give the stopper the field's encoder"
            )
        values = self.field.prototype_values(rows, [self.tasks[j] for j in index], self.encoder)
        known = np.isfinite(values)
        improved = known & (values > self.best[index])
        self.best[index[improved]] = values[improved]
        self.since_best[index] = np.where(improved | ~known, 0, self.since_best[index] + 1)
        return known & (self.since_best[index] >= self.patience)
