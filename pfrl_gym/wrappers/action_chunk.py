"""Action chunking: one agent step executes ``H`` env steps (VLA-style chunked control).

PF-RL counts progress in chunks (METHOD.md: "one chunk = ``H`` env steps"), so the
agent acts on the chunked env and every transition it sees is ``o_t -> o_{t+H}``.
"""

from __future__ import annotations

from collections import deque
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

    How much of a chunk runs (all three keep the ``H * A`` action space):

    - open loop (default): all ``H`` actions, one policy query per ``H`` env steps;
    - receding horizon, ``execute_steps=k``: the first ``k`` actions, then the policy is
      queried again from the new observation;
    - temporal ensembling (ACT, Zhao et al. 2023), ``temporal_ensemble=m``: one env step per
      ``step``; the executed action averages every stored chunk's prediction for the current
      time, the chunk predicted ``i`` queries ago weighted ``exp(-m * (n - 1 - i))`` among the
      ``n`` that cover it (the oldest weighs most, as in ACT).

    :param env: env with a ``Box`` action space.
    :param chunk_size: ``H``, env actions per chunk.
    :param success_key: info key holding the success flag; ``None`` tries ``SUCCESS_KEYS``.
        A given key must be in every step's info.
    :param execute_steps: ``k`` in ``1..H``: env steps run per chunk (``None``: ``H``).
    :param temporal_ensemble: ACT's ``m >= 0`` (``None``: no ensembling; excludes ``execute_steps``).
    """

    def __init__(
        self,
        env: gym.Env,
        chunk_size: int,
        success_key: str | None = None,
        execute_steps: int | None = None,
        temporal_ensemble: float | None = None,
    ):
        super().__init__(env)
        if not isinstance(env.action_space, spaces.Box):
            raise ValueError(
                f"ActionChunkWrapper needs a Box action space, got {env.action_space}; "
                "discretised or dict actions are not supported."
            )
        if int(chunk_size) != chunk_size or chunk_size < 1:
            raise ValueError(f"chunk_size must be a positive integer, got {chunk_size!r}")
        self.chunk_size = int(chunk_size)
        if temporal_ensemble is not None:
            if execute_steps not in (None, 1):
                raise ValueError("temporal_ensemble runs one env step per chunk: leave execute_steps unset")
            if not temporal_ensemble >= 0:
                raise ValueError(f"temporal_ensemble (ACT's m) must be >= 0, got {temporal_ensemble!r}")
            execute_steps = 1
        if execute_steps is None:
            execute_steps = self.chunk_size
        if int(execute_steps) != execute_steps or not 1 <= execute_steps <= self.chunk_size:
            raise ValueError(
                f"execute_steps must be an integer in 1..chunk_size={self.chunk_size}, got {execute_steps!r}"
            )
        self.execute_steps = int(execute_steps)
        self.temporal_ensemble = None if temporal_ensemble is None else float(temporal_ensemble)
        self.success_key = success_key
        inner = env.action_space
        self._inner_shape = inner.shape
        self._past_chunks: deque[np.ndarray] = deque(maxlen=self.chunk_size)
        self.action_space = spaces.Box(
            low=np.tile(inner.low.ravel(), self.chunk_size),
            high=np.tile(inner.high.ravel(), self.chunk_size),
            dtype=inner.dtype,
        )

    def reset(self, **kwargs: Any) -> tuple[Any, dict[str, Any]]:
        self._past_chunks.clear()
        return self.env.reset(**kwargs)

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
        if self.temporal_ensemble is not None:
            chunk = self._ensembled(chunk)
        chunk = chunk[: self.execute_steps]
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

    def _ensembled(self, chunk: np.ndarray) -> np.ndarray:
        """ACT's temporal ensemble of this step's action over the stored chunks (``(1, *A)``)."""
        self._past_chunks.append(np.asarray(chunk, dtype=np.float64))
        n = len(self._past_chunks)
        # the chunk stored i queries before the newest predicted the current step at its index i
        predictions = np.stack([past[n - 1 - k] for k, past in enumerate(self._past_chunks)])
        weights = np.exp(-self.temporal_ensemble * np.arange(n))  # index 0 = the oldest chunk
        averaged = np.tensordot(weights / weights.sum(), predictions, axes=1)
        return averaged.astype(chunk.dtype)[None]

    def _step_success(self, info: dict[str, Any]) -> bool | None:
        if self.success_key is None and not any(key in info for key in SUCCESS_KEYS):
            return None
        return read_success(info, self.success_key)
