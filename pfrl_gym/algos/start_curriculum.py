"""Where GRPO's groups start: a start curriculum that spends rollouts on starts whose groups can disagree.

A GRPO group learns only when its rollouts disagree (eq. sim_advantage: ``A_GRPO = 0`` for a
group that all succeeded or all failed). :class:`~pfrl_gym.algos.groups.GroupRolloutEnv` cycles
its groups through the reset seeds (``seed + i * n_k + r_k``), so every start gets the same
share of the rollouts, the solved ones and the hopeless ones included; on mw-ft 24-47% of the
groups end uniform (``benchmarks/mw-ft-groups/notes.md``).

:class:`StartCurriculum` draws each iteration's group starts from a fixed pool of reset seeds per
env id (``base + 0 .. pool_size - 1``; on ``pfrl_gym/MetaWorld-*`` a pool of 50 is the task's 50
variations), with probability proportional to the start's *learnability*
``p (1 - p) + floor``, where ``p`` is the success rate of the last group that started there (a
start no group has tried counts as ``prior``). ``p (1 - p)`` is the variance of a rollout's binary
reward, the expected size of ``A_GRPO`` before normalisation, and is largest where half the
rollouts succeed, as in the learnability score of Rutherford et al. (2024, "No regrets") and
the level replay of Jiang et al. (2021); ``floor`` keeps every start in the draw, so a start
given up as solved or hopeless is still visited now and then and its estimate refreshed. Starts
within an iteration are distinct. Like DAPO's dynamic sampling it avoids groups without signal,
but before the rollouts instead of after, so no env step is spent on them.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

__all__ = ["START_SAMPLINGS", "StartCurriculum"]

#: how group starts are chosen: cycling through the reset seeds (every start in turn, the default) or
#: drawn from a fixed pool by learnability (:class:`StartCurriculum`)
START_SAMPLINGS = ("cycle", "learnability")


class StartCurriculum:
    """Draws the reset seeds of an iteration's groups by learnability ``p (1 - p) + floor`` (module docstring).

    :param pool_size: distinct starts per env id: seeds ``base + 0 .. pool_size - 1``.
    :param floor: added to every start's weight (> 0: no start is ever left out).
    :param prior: the success rate assumed for a start no group has tried (0.5: tried first).
    :param seed: seed of the draws.
    """

    def __init__(self, pool_size: int, floor: float = 0.02, prior: float = 0.5, seed: int = 0):
        if isinstance(pool_size, bool) or not isinstance(pool_size, (int, np.integer)) or pool_size < 1:
            raise ValueError(f"start pool_size must be a positive int, got {pool_size!r}")
        if not floor > 0:
            raise ValueError(f"start curriculum floor must be positive (every start stays reachable), got {floor!r}")
        if not 0.0 <= prior <= 1.0:
            raise ValueError(f"start curriculum prior must be a success rate in [0, 1], got {prior!r}")
        self.pool_size = int(pool_size)
        self.floor = float(floor)
        self.prior = float(prior)
        self.rng = np.random.default_rng(seed)
        #: per env id, the last observed success rate of each pool start (NaN: never tried)
        self.success_rates: dict[str, np.ndarray] = {}
        #: per env id, how many groups have started from each pool start
        self.visits: dict[str, np.ndarray] = {}

    def weights(self, env_id: str) -> np.ndarray:
        """``(pool_size,)`` draw probabilities of ``env_id``'s starts."""
        rates, _ = self._pool(env_id)
        p = np.where(np.isnan(rates), self.prior, rates)
        weight = p * (1.0 - p) + self.floor
        return weight / weight.sum()

    def draw(self, env_ids: Sequence[str], base: int) -> np.ndarray:
        """``(n_groups,)`` reset seeds, one per group (``env_ids`` has one id per group), distinct per env id."""
        seeds = np.zeros(len(env_ids), dtype=np.int64)
        for env_id in dict.fromkeys(env_ids):
            groups = [k for k, other in enumerate(env_ids) if other == env_id]
            if len(groups) > self.pool_size:
                raise ValueError(
                    f"{len(groups)} groups of {env_id} draw distinct starts from a pool of {self.pool_size}; "
                    "raise start_pool to at least the number of groups per env id"
                )
            picks = self.rng.choice(self.pool_size, size=len(groups), replace=False, p=self.weights(env_id))
            seeds[groups] = int(base) + picks
        return seeds

    def observe(self, env_ids: Sequence[str], seeds: np.ndarray, base: int, successes: np.ndarray) -> None:
        """Record each group's success rate (``successes``: ``(n_groups, group_size)``) at its start."""
        successes = np.asarray(successes, dtype=np.float64)
        if successes.ndim != 2 or len(successes) != len(env_ids) or len(seeds) != len(env_ids):
            raise ValueError(
                f"need one seed and one row of successes per group ({len(env_ids)}), got seeds of shape "
                f"{np.shape(seeds)} and successes of shape {successes.shape}"
            )
        for env_id, seed, row in zip(env_ids, np.asarray(seeds) - int(base), successes, strict=True):
            if not 0 <= seed < self.pool_size:
                raise ValueError(f"start seed {seed + int(base)} lies outside {env_id}'s pool of {self.pool_size}")
            rates, visits = self._pool(env_id)
            rates[seed] = row.mean()
            visits[seed] += 1

    def summary(self) -> dict[str, float]:
        """Log metrics: the share of pool starts tried, and of tried ones last seen mixed / all-fail / all-success."""
        rates = np.concatenate(list(self.success_rates.values()) or [np.zeros(0)])
        tried = rates[~np.isnan(rates)]
        if not tried.size:
            return {"starts/tried": 0.0}
        return {
            "starts/tried": float(tried.size / rates.size),
            "starts/mixed": float(np.mean((tried > 0) & (tried < 1))),
            "starts/all_fail": float(np.mean(tried == 0)),
            "starts/all_success": float(np.mean(tried == 1)),
        }

    def _pool(self, env_id: str) -> tuple[np.ndarray, np.ndarray]:
        """``env_id``'s success rates and visit counts, created (untried) on first use."""
        if env_id not in self.success_rates:
            self.success_rates[env_id] = np.full(self.pool_size, np.nan)
            self.visits[env_id] = np.zeros(self.pool_size, dtype=np.int64)
        return self.success_rates[env_id], self.visits[env_id]
