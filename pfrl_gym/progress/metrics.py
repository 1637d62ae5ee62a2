"""Diagnostics of a learned progress signal."""

from __future__ import annotations

import numpy as np

__all__ = ["value_order_correlation"]


def _ranks(values: np.ndarray) -> np.ndarray:
    """Average ranks (ties share the mean of their positions), 0-based."""
    order = np.argsort(values, kind="mergesort")
    sorted_values = values[order]
    ranks = np.empty(len(values), dtype=np.float64)
    boundaries = np.flatnonzero(np.diff(sorted_values)) + 1
    for group in np.split(np.arange(len(values)), boundaries):
        ranks[order[group]] = group.mean()
    return ranks


def value_order_correlation(values: np.ndarray) -> float:
    """Spearman rank correlation of a trajectory's values with time (GVL's VOC).

    1 means the values rise monotonically along the trajectory, -1 that they fall;
    constant values (or fewer than two) give 0.
    """
    values = np.asarray(values, dtype=np.float64).ravel()
    if len(values) < 2 or np.ptp(values) == 0:
        return 0.0
    value_ranks = _ranks(values)
    time_ranks = np.arange(len(values), dtype=np.float64)
    value_ranks -= value_ranks.mean()
    time_ranks -= time_ranks.mean()
    return float(value_ranks @ time_ranks / np.sqrt((value_ranks @ value_ranks) * (time_ranks @ time_ranks)))
