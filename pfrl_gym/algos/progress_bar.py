"""A progress bar counted on ``model.num_timesteps`` (``learn(progress_bar=True)`` and ``pfrl-zoo -P``).

SB3's own bar advances by ``n_envs`` per callback call, which is right for PPO and SAC
but not for PF-GRPO (one call per iteration of thousands of env steps, no VecEnv) nor for
a resumed run (it starts at 0). This bar reads the model's step counter instead.
"""

from __future__ import annotations

from stable_baselines3.common.callbacks import BaseCallback

__all__ = ["TimestepProgressBar"]


class TimestepProgressBar(BaseCallback):
    """A rich/tqdm bar from the model's step count at the start of ``learn`` to ``total``.

    It shows steps, rate and time left, and the latest ``train/loss`` where the algorithm
    passes its ``metrics`` to the callbacks (PF-AWR / BC do).

    :param total: the run's whole budget in timesteps (a resumed run starts part-way).
    """

    def __init__(self, total: int):
        super().__init__()
        self.total = int(total)
        self._shown = 0
        self._bar = None

    def _on_training_start(self) -> None:
        from tqdm.rich import tqdm  # rich and tqdm come with SB3's progress-bar extra (and rl-zoo)

        self._shown = self.num_timesteps
        self._bar = tqdm(total=self.total, initial=self._shown)

    def _on_step(self) -> bool:
        self._bar.update(max(self.num_timesteps - self._shown, 0))
        self._shown = max(self.num_timesteps, self._shown)
        metrics = self.locals.get("metrics")
        if isinstance(metrics, dict) and "train/loss" in metrics and self.n_calls % 50 == 0:
            self._bar.set_postfix(loss=f"{metrics['train/loss']:.3g}", refresh=False)
        return True

    def _on_training_end(self) -> None:
        self._bar.refresh()
        self._bar.close()
