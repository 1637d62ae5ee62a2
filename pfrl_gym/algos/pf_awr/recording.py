"""Step-level records of chunked rollouts, so online episodes enter the dataset exactly as demonstrations do.

Offline demonstrations are stored per env step (``chunk_size = H``, per-step actions), and the
field's step calibration counts ``d = (g - t) / H`` chunks on them. A chunked rollout only shows
the policy one observation per chunk. :class:`StepRecorder` sits under the instruction and
chunk wrappers (``make_group_vec_env(..., base_wrapper=StepRecorder)``) and keeps every raw
observation and executed (clipped) env action of the running episode, so a rollout becomes a
step-level :class:`~pfrl_gym.data.Trajectory` with the same layout, units and imitation targets
as a demonstration collected by ``collect_demos``.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pfrl_gym.data.trajectory import TaskKey, Trajectory

__all__ = ["StepRecorder", "recorded_trajectory"]


class StepRecorder(gym.Wrapper):
    """Keeps the current episode's raw observations ``o_0 .. o_T`` and env actions ``a_0 .. a_{T-1}``.

    :param env: an env with a ``Box`` observation space (the raw env, below any instruction wrapper).
    """

    def __init__(self, env: gym.Env):
        super().__init__(env)
        if not isinstance(env.observation_space, spaces.Box):
            raise ValueError(
                f"StepRecorder stores flat observation vectors, but {env} observes {env.observation_space}; "
                "record below the instruction wrapper, on an env with a Box observation space"
            )
        self._observations: list[np.ndarray] = []
        self._actions: list[np.ndarray] = []

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        observation, info = self.env.reset(**kwargs)
        self._observations = [np.array(observation, dtype=np.float32).ravel()]
        self._actions = []
        return observation, info

    def step(self, action: np.ndarray) -> tuple[Any, Any, bool, bool, dict[str, Any]]:
        observation, reward, terminated, truncated, info = self.env.step(action)
        self._actions.append(np.array(action, dtype=np.float32).ravel())
        self._observations.append(np.array(observation, dtype=np.float32).ravel())
        return observation, reward, terminated, truncated, info

    @property
    def num_steps(self) -> int:
        """Env steps recorded since the last reset."""
        return len(self._actions)

    def recorded(self) -> tuple[np.ndarray, np.ndarray]:
        """``(observations (T + 1, D), actions (T, A))`` of the episode so far (what a worker sends back)."""
        if not self._actions:
            raise ValueError("StepRecorder holds no env step yet: run an episode (reset, then step) first")
        return np.stack(self._observations), np.stack(self._actions)

    def trajectory(
        self, success: bool, task: TaskKey, instruction: str | None, info: dict[str, Any] | None = None
    ) -> Trajectory:
        """The recorded episode as a step-level trajectory with actions (the ``collect_demos`` layout)."""
        return recorded_trajectory(self.recorded(), success, task, instruction, info)


def recorded_trajectory(
    recorded: tuple[np.ndarray, np.ndarray],
    success: bool,
    task: TaskKey,
    instruction: str | None,
    info: dict[str, Any] | None = None,
) -> Trajectory:
    """:meth:`StepRecorder.recorded`'s arrays as a step-level trajectory with actions."""
    observations, actions = recorded
    return Trajectory(observations, success, task, actions=actions, instruction=instruction, info=dict(info or {}))
