"""Action chunking: one agent step executes ``H`` env steps (VLA-style chunked control).

PF-RL counts progress in chunks (METHOD.md: "one chunk = ``H`` env steps"), so the
agent acts on the chunked env and every transition it sees is ``o_t -> o_{t+H}``.
"""

from __future__ import annotations

from typing import Any, SupportsFloat

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pfrl_gym.wrappers.success import SUCCESS_KEYS, read_success

__all__ = ["ActionChunkWrapper"]


class ActionChunkWrapper(gym.Wrapper):
    """Execute a chunk of ``chunk_size`` actions per ``step``.

    The action space is the inner Box tiled ``chunk_size`` times and flattened:
    ``Box(chunk_size * prod(inner.shape))``, chunk-major (``action[k*A:(k+1)*A]`` is
    the ``k``-th env action). ``step`` runs the actions in order and stops early at
    termination or truncation. It returns the observation after the last executed
    step, the summed reward, the last step's ``info`` plus

    - ``info["chunk_steps"]``: the number of env steps executed (``1..chunk_size``);
    - ``info["is_success"]``: ``True`` if any executed step succeeded (read with
      :func:`pfrl_gym.wrappers.success.read_success`: ``is_success``, else Meta-World's
      ``success``). Without ``success_key`` the entry is left out when no step reported
      a success key, so SB3's success-rate logging stays honest.

    :param env: env with a ``Box`` action space.
    :param chunk_size: ``H``, env steps per agent step.
    :param success_key: info key holding the success flag; ``None`` tries ``SUCCESS_KEYS``.
        A given key must be in every step's info.
    """

    def __init__(self, env: gym.Env, chunk_size: int, success_key: str | None = None):
        super().__init__(env)
        if not isinstance(env.action_space, spaces.Box):
            raise ValueError(
                f"ActionChunkWrapper needs a Box action space, got {env.action_space}; "
                "discretised or dict actions are not supported."
            )
        if int(chunk_size) != chunk_size or chunk_size < 1:
            raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
        self.chunk_size = int(chunk_size)
        self.success_key = success_key
        inner = env.action_space
        self._inner_shape = inner.shape
        self.action_space = spaces.Box(
            low=np.tile(inner.low.ravel(), self.chunk_size),
            high=np.tile(inner.high.ravel(), self.chunk_size),
            dtype=inner.dtype,
        )

    @property
    def single_action_dim(self) -> int:
        """``A``: the size of one inner env action."""
        return int(np.prod(self._inner_shape))

    def step(self, action: np.ndarray) -> tuple[Any, SupportsFloat, bool, bool, dict[str, Any]]:
        action = np.asarray(action)
        if action.size != self.action_space.shape[0]:
            raise ValueError(
                f"a chunk action needs {self.action_space.shape[0]} values (chunk_size={self.chunk_size} "
                f"x action_dim={self.single_action_dim}), got shape {action.shape}"
            )
        chunk = action.reshape(self.chunk_size, *self._inner_shape)
        total_reward = 0.0
        any_success: bool | None = None
        terminated = truncated = False
        observation, info, steps = None, {}, 0
        for env_action in chunk:
            observation, reward, terminated, truncated, info = self.env.step(env_action)
            steps += 1
            total_reward += float(reward)
            success = self._step_success(info)
            if success is not None:
                any_success = bool(any_success) or success
            if terminated or truncated:
                break
        info = dict(info)
        info["chunk_steps"] = steps
        if any_success is not None:
            info["is_success"] = any_success
        return observation, total_reward, terminated, truncated, info

    def _step_success(self, info: dict[str, Any]) -> bool | None:
        if self.success_key is None and not any(key in info for key in SUCCESS_KEYS):
            return None
        return read_success(info, self.success_key)
