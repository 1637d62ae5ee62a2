"""Diagnostics of a learned progress signal (VOC, rank correlation) and of outcomes (success per task)."""

from __future__ import annotations

import numpy as np

__all__ = ["rank_correlation", "task_success_rates", "value_order_correlation"]


def _ranks(values: np.ndarray) -> np.ndarray:
    """Average ranks (ties share the mean of their positions), 0-based."""
    order = np.argsort(values, kind="mergesort")
    sorted_values = values[order]
    ranks = np.empty(len(values), dtype=np.float64)
    boundaries = np.flatnonzero(np.diff(sorted_values)) + 1
    for group in np.split(np.arange(len(values)), boundaries):
        ranks[order[group]] = group.mean()
    return ranks


def rank_correlation(a: np.ndarray, b: np.ndarray) -> float:
    """Spearman rank correlation of two equally long sequences (0 if either is constant or shorter than 2)."""
    a = np.asarray(a, dtype=np.float64).ravel()
    b = np.asarray(b, dtype=np.float64).ravel()
    if len(a) != len(b):
        raise ValueError(f"rank_correlation needs equally long sequences, got {len(a)} and {len(b)}")
    if len(a) < 2 or np.ptp(a) == 0 or np.ptp(b) == 0:
        return 0.0
    ranks_a, ranks_b = _ranks(a), _ranks(b)
    ranks_a -= ranks_a.mean()
    ranks_b -= ranks_b.mean()
    return float(ranks_a @ ranks_b / np.sqrt((ranks_a @ ranks_a) * (ranks_b @ ranks_b)))


def value_order_correlation(values: np.ndarray) -> float:
    """Spearman rank correlation of a trajectory's values with time (GVL's VOC).

    1 means the values rise monotonically along the trajectory, -1 that they fall;
    constant values (or fewer than two) give 0.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    return rank_correlation(values, np.arange(len(values)))


def task_success_rates(tasks: np.ndarray | None, successes: np.ndarray) -> dict[str, float]:
    """Success rate of each task among ``tasks`` (one entry per episode), in order of first appearance.

    Empty when ``tasks`` is ``None`` or names a single task: the overall rate says it all then.
    """
    if tasks is None:
        return {}
    names = list(dict.fromkeys(np.asarray(tasks).tolist()))
    if len(names) < 2:
        return {}
    successes = np.asarray(successes, dtype=bool)
    return {name: float(successes[np.asarray(tasks) == name].mean()) for name in names}
