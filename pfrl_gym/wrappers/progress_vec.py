"""The SB3 ``VecEnvWrapper`` form of :class:`~pfrl_gym.wrappers.progress_reward.ProgressRewardWrapper`.

It evaluates the field once per batch for all envs, and scores a finished
episode's last step against ``info["terminal_observation"]`` (SB3 VecEnvs return
the next episode's reset observation in its place). rl-zoo uses it through
``vec_env_wrapper``, e.g. in a hyperparameter YAML::

    vec_env_wrapper:
      - pfrl_gym.wrappers.ProgressRewardVecWrapper:
          mode: add
"""

from __future__ import annotations

import os
from typing import Any

import numpy as np
from stable_baselines3.common.vec_env import VecEnv, VecEnvWrapper
from stable_baselines3.common.vec_env.base_vec_env import VecEnvObs, VecEnvStepReturn

from pfrl_gym.progress import ProgressField
from pfrl_gym.wrappers.progress_reward import ProgressShaper

__all__ = ["ProgressRewardVecWrapper"]


class ProgressRewardVecWrapper(VecEnvWrapper):
    """Progress-Field advantages for every env of a VecEnv (``shaper_options`` as :class:`ProgressShaper`).

    ``task`` defaults to the first env's ``task_name`` attribute.
    """

    def __init__(
        self,
        venv: VecEnv,
        progress_field: ProgressField | str | os.PathLike | None = None,
        mode: str = "add",
        scale: float = 1.0,
        learn: bool = True,
        **shaper_options: Any,
    ):
        super().__init__(venv)
        if shaper_options.get("task") is None:
            names = venv.get_attr("task_name") if venv.has_attr("task_name") else [None]
            shaper_options["task"] = names[0] if names[0] is not None else 0
        self.shaper = ProgressShaper(
            venv.observation_space, venv.num_envs, progress_field, mode, scale, learn, **shaper_options
        )

    @property
    def progress_field(self) -> ProgressField | None:
        return self.shaper.field

    def reset(self) -> VecEnvObs:
        obs = self.venv.reset()
        infos = self.shaper.on_reset(self._split(obs), np.arange(self.num_envs))
        for reset_info, info in zip(self.reset_infos, infos, strict=False):
            reset_info.update(info)
        return obs

    def step_wait(self) -> VecEnvStepReturn:
        obs, rewards, dones, infos = self.venv.step_wait()
        reached = self._split(obs)
        for i in np.flatnonzero(dones):
            reached[i] = infos[i]["terminal_observation"]
        shaped = self.shaper.on_step(reached, rewards, dones, infos)
        finished = np.flatnonzero(dones)
        if len(finished):
            self.shaper.on_reset([self._split(obs)[i] for i in finished], finished)
        return obs, shaped, dones, infos

    def env_method(self, method_name: str, *method_args, indices=None, **method_kwargs) -> list[Any]:
        """``compute_reward`` is shaped (hindsight replay, as the one-env wrapper's); other methods pass through."""
        if method_name != "compute_reward":
            return self.venv.env_method(method_name, *method_args, indices=indices, **method_kwargs)
        achieved_goal, desired_goal, infos = method_args
        targets = range(self.num_envs) if indices is None else [indices] if isinstance(indices, int) else indices
        return [
            self.shaper.relabelled_rewards(
                achieved_goal,
                desired_goal,
                infos,
                lambda *args, i=i: self.venv.env_method("compute_reward", *args, indices=[i])[0],
            )
            for i in targets
        ]

    def _split(self, obs: VecEnvObs) -> list[Any]:
        """Per-env observations from a batched (array or dict of arrays) VecEnv observation."""
        if isinstance(obs, dict):
            return [{key: value[i] for key, value in obs.items()} for i in range(self.num_envs)]
        return list(obs)
