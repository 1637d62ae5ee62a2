"""PointReach: a tiny 2-D goal-reaching task for tests, docs and smoke benchmarks.

A point moves in the square ``[-1, 1]^2`` by velocity commands; the episode
succeeds (and terminates) when the point is within ``success_radius`` of the
goal, and is truncated by the registered ``max_episode_steps``. Observations are
``[x, y, goal_x, goal_y]``; ``reset(seed=s)`` always gives the same start and goal.
"""

from __future__ import annotations

from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = ["PointReachEnv", "PointReachExpert"]


class PointReachEnv(gym.Env):
    """2-D point mass reaching a goal, with ``info["is_success"]``.

    :param step_size: distance moved per step for a unit action.
    :param success_radius: goal tolerance.
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 20}
    instruction = "reach the goal"
    task_name = "point-reach"

    def __init__(self, step_size: float = 0.1, success_radius: float = 0.05, render_mode: str | None = None):
        self.step_size = float(step_size)
        self.success_radius = float(success_radius)
        self.render_mode = render_mode
        self.observation_space = spaces.Box(-1.0, 1.0, shape=(4,), dtype=np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self._position = np.zeros(2, dtype=np.float32)
        self._goal = np.zeros(2, dtype=np.float32)

    def _observation(self) -> np.ndarray:
        return np.concatenate([self._position, self._goal]).astype(np.float32)

    def _distance(self) -> float:
        return float(np.linalg.norm(self._position - self._goal))

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        self._position = self.np_random.uniform(-0.9, 0.9, size=2).astype(np.float32)
        self._goal = self.np_random.uniform(-0.9, 0.9, size=2).astype(np.float32)
        return self._observation(), {"is_success": False, "distance": self._distance()}

    def step(self, action: np.ndarray):
        action = np.clip(np.asarray(action, dtype=np.float32), -1.0, 1.0)
        self._position = np.clip(self._position + self.step_size * action, -1.0, 1.0).astype(np.float32)
        distance = self._distance()
        success = distance < self.success_radius
        reward = 1.0 if success else 0.0
        return self._observation(), reward, success, False, {"is_success": success, "distance": distance}

    def render(self) -> np.ndarray | None:
        if self.render_mode != "rgb_array":
            return None
        size = 64
        frame = np.full((size, size, 3), 255, dtype=np.uint8)

        def pixel(point: np.ndarray) -> tuple[int, int]:
            col, row = ((point + 1.0) / 2.0 * (size - 1)).round().astype(int)
            return int(size - 1 - row), int(col)

        for point, colour in ((self._goal, (0, 160, 0)), (self._position, (200, 0, 0))):
            row, col = pixel(point)
            frame[max(row - 2, 0) : row + 3, max(col - 2, 0) : col + 3] = colour
        return frame


class PointReachExpert:
    """Moves straight at the goal at full speed (a proportional controller, saturated)."""

    def __init__(self, env: gym.Env):
        self.step_size = float(env.unwrapped.step_size)

    def reset(self, observation: np.ndarray, info: dict) -> None:
        pass

    def act(self, observation: np.ndarray) -> np.ndarray:
        position, goal = observation[:2], observation[2:4]
        return np.clip((goal - position) / self.step_size, -1.0, 1.0).astype(np.float32)
