"""What the iteration-based algorithms (PF-GRPO, online PF-AWR) share: the start of ``learn`` and the log line.

Both learn in iterations of whole episodes (collect, then update), count env steps as
timesteps, call callbacks once per iteration, and log once per iteration.
"""

from __future__ import annotations

import time
from collections.abc import Iterator
from contextlib import contextmanager

from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.type_aliases import MaybeCallback
from stable_baselines3.common.utils import configure_logger

from pfrl_gym.algos.progress_bar import TimestepProgressBar

__all__ = ["IterationLearner", "timed_phase"]


@contextmanager
def timed_phase(metrics: dict[str, float], phase: str) -> Iterator[None]:
    """Record the wall-clock seconds of the ``with`` block as ``metrics["time/<phase>_s"]``."""
    start = time.perf_counter()
    try:
        yield
    finally:
        metrics[f"time/{phase}_s"] = time.perf_counter() - start


class IterationLearner(BaseAlgorithm):
    """An SB3 algorithm whose ``learn`` loop runs whole iterations (``self.iteration`` counts them)."""

    iteration: int

    def _start_iterations(
        self,
        total_timesteps: int,
        callback: MaybeCallback,
        tb_log_name: str,
        reset_num_timesteps: bool,
        progress_bar: bool,
    ) -> tuple[int, BaseCallback]:
        """Reset or continue the counters, set up the logger and callbacks; the absolute step target."""
        self.start_time = time.time_ns()
        if reset_num_timesteps:
            self.num_timesteps, self.iteration = 0, 0
        else:
            total_timesteps += self.num_timesteps
        self._total_timesteps = total_timesteps
        self._num_timesteps_at_start = self.num_timesteps
        if not self._custom_logger:
            self._logger = configure_logger(self.verbose, self.tensorboard_log, tb_log_name, reset_num_timesteps)
        if progress_bar:  # SB3's bar counts n_envs per callback call; these call once per iteration
            given = callback if isinstance(callback, list) else [callback]
            callback = [c for c in given if c is not None] + [TimestepProgressBar(total_timesteps)]
        return total_timesteps, self._init_callback(callback, progress_bar=False)

    def warm_up_field(self, updates: int, batch_size: int, encoder) -> dict[str, float]:
        """Train a field that has never trained (a BC start: BC's loss never reads it) before the first iteration.

        BC leaves its field untouched so that imitation costs only the policy's steps; the
        algorithms that read ``A_prog`` pay for the field when they start from such a run,
        ``updates`` steps of eq. pf_loss on the data already in its buffer (the demonstrations).
        """
        field = self.progress_field
        if updates <= 0 or field.num_updates > 0 or field.buffer is None or len(field.buffer) == 0:
            return {}
        start = time.perf_counter()
        for _ in range(updates):
            metrics = field.update(batch_size, encoder)
        seconds = time.perf_counter() - start
        if self.verbose >= 1:
            episodes = len(field.buffer)
            print(f"warmed up the progress field: {updates} updates on its {episodes} episodes ({seconds:.0f} s)")
        return {**{f"progress/{k}": v for k, v in metrics.items()}, "time/field_warmup_s": seconds}

    def _log_iteration(self, metrics: dict[str, float]) -> None:
        """Record ``metrics`` and the time/* counters, and dump at the current env step."""
        elapsed = max((time.time_ns() - self.start_time) / 1e9, 1e-9)
        for key, value in metrics.items():
            self.logger.record(key, value)
        self.logger.record("time/iterations", self.iteration)
        self.logger.record("time/fps", int((self.num_timesteps - self._num_timesteps_at_start) / elapsed))
        self.logger.record("time/total_timesteps", self.num_timesteps)
        self.logger.dump(step=self.num_timesteps)
