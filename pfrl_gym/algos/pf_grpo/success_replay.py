"""Success replay: a PF-GRPO run's earlier successful rollouts, imitated beside the clipped surrogate.

GRPO's signal lives in one iteration: a start whose group all failed teaches nothing, and a success
found once is forgotten by the next iteration unless it is found again. Online PF-AWR (the paper's
conservative recipe) keeps every rollout and imitates the successes, weighted by
``exp(A_prog / beta)`` (eq. offline_awbc). :class:`SuccessReplay` gives PF-GRPO that memory as an
auxiliary term of its update (in the spirit of self-imitation learning): each minibatch of eq. grpo
also takes the weighted negative log-likelihood of a minibatch of stored successful decision steps,

``L = L_grpo + c * sum_j w_j * (-log pi(a_j | s_j)) / sum_j w_j``,
``w_j = min(exp(A_prog_j / beta), w_max)`` (uniform when ``beta`` is ``None``),

with ``A_prog_j`` the progress advantage the step got when it was scored (eq. progress_advantage,
its own terminal as the goal; after ``progress_credit``, before any baseline or scaling). PF-GRPO's
``success_replay_steps`` uses the same weighted NLL as a phase of its own instead: ``K`` steps on the
store alone after the surrogate epochs, with a separate optimiser and learning rate. The store
is first in, first out, ``capacity`` decision steps. It is not saved with a model: a loaded run
starts with an empty store.
"""

from __future__ import annotations

from collections import deque
from collections.abc import Sequence

import numpy as np
import torch as th

from pfrl_gym.algos.groups import GroupEpisode

__all__ = ["SuccessReplay"]


class SuccessReplay:
    """First-in-first-out store of successful rollouts' decision steps and their imitation weights.

    :param capacity: decision steps kept (the oldest episodes leave first; at least one episode stays).
    :param beta: advantage temperature of the weights (``None``: every stored step weighs 1).
    :param weight_max: upper bound of a weight (eq. offline_awbc's clip).
    :param seed: seed of the minibatch sampler.
    """

    def __init__(self, capacity: int, beta: float | None = None, weight_max: float = 20.0, seed: int | None = None):
        if not capacity >= 1:
            raise ValueError(f"success replay capacity must be a positive number of decision steps, got {capacity!r}")
        if beta is not None and not beta > 0:
            raise ValueError(f"success replay beta must be positive (or None for uniform weights), got {beta!r}")
        if not weight_max > 0:
            raise ValueError(f"success replay weight_max must be positive, got {weight_max!r}")
        self.capacity, self.beta, self.weight_max = int(capacity), beta, float(weight_max)
        self._episodes: deque[tuple[np.ndarray, np.ndarray, np.ndarray]] = deque()
        self._size = 0
        self._rng = np.random.default_rng(seed)
        self._flat: tuple[np.ndarray, np.ndarray, np.ndarray] | None = None

    def __len__(self) -> int:
        """Stored decision steps."""
        return self._size

    def add(self, episodes: Sequence[GroupEpisode], progress: Sequence[np.ndarray] | None = None) -> int:
        """Store the successful ``episodes`` (``progress``: their per-step ``A_prog``, needed when ``beta`` is set).

        Returns how many decision steps were added.
        """
        if self.beta is not None and progress is None:
            raise ValueError(
                "success replay with beta set weights steps by A_prog, but this iteration has none: train the "
                "field (lambda_prog != 0) or use success_replay_beta=None for uniform weights"
            )
        added = 0
        for j, episode in enumerate(episodes):
            if not episode.success or episode.num_steps == 0:
                continue
            weights = np.ones(episode.num_steps, dtype=np.float32)
            if self.beta is not None:
                advantage = np.asarray(progress[j], dtype=np.float64)
                weights = np.minimum(np.exp(advantage / self.beta), self.weight_max).astype(np.float32)
            observations = np.asarray(episode.observations[:-1], dtype=np.float32)
            self._episodes.append((observations, np.asarray(episode.actions, dtype=np.float32), weights))
            self._size += episode.num_steps
            added += episode.num_steps
        while self._size > self.capacity and len(self._episodes) > 1:
            self._size -= len(self._episodes.popleft()[2])
        if added:
            self._flat = None
        return added

    def sample(self, batch_size: int, device: th.device | str) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """``(observations, action chunks, weights)`` of ``batch_size`` steps drawn uniformly with replacement."""
        if self._size == 0:
            raise ValueError("the success replay is empty: add a successful rollout first")
        observations, actions, weights = self._flattened()
        index = self._rng.integers(0, self._size, size=batch_size)
        return tuple(th.as_tensor(a[index], device=device) for a in (observations, actions, weights))  # type: ignore[return-value]

    def summary(self) -> dict[str, float]:
        """``replay/steps``, ``replay/episodes`` and the stored weights' mean (log keys)."""
        metrics = {"replay/steps": float(self._size), "replay/episodes": float(len(self._episodes))}
        if self._size:
            metrics["replay/weight_mean"] = float(self._flattened()[2].mean())
        return metrics

    def _flattened(self) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """The stored episodes concatenated (observations, chunks, weights), built once per change of the store."""
        if self._flat is None:
            self._flat = tuple(np.concatenate(parts) for parts in zip(*self._episodes, strict=True))  # type: ignore[assignment]
        return self._flat
