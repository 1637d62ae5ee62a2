"""Meta-World MT10 / MT50 as ONE env: every reset picks a (task, variation), the instruction says which.

``pfrl_gym/MetaWorld-MT10-v3`` holds Meta-World's ten MT10 tasks and their 50 variations
each, 500 starts in all, behind one observation and action space, so that one
instruction-conditioned policy, one dataset and one Progress Field cover all of them and
everything that takes one env id (``pfrl-zoo train``, ``collect_demos``, the evaluation,
PF-GRPO's groups) works unchanged::

    env = gym.make("pfrl_gym/MetaWorld-MT10-v3")
    obs, info = env.reset(seed=13)       # start 13: task 13 % 10 = "drawer-close-v3", variation 13 // 10 = 1
    env.unwrapped.task_name, env.unwrapped.instruction   # ("drawer-close-v3", "close the drawer")

Start ``k`` (``reset(seed=k)`` with ``k < 500``, or ``reset(options={"task_idx": k})``) is
variation ``k // n_tasks`` of task ``k % n_tasks``. Interleaving the tasks (rather than
50 starts of one task, then the next) makes any run of consecutive seeds cover the tasks
evenly: 100 demonstrations from one seed are 10 per task, and the 10 groups of one
PF-GRPO iteration are one per task. The evaluation protocol (each start once) is then
Meta-World's MT10 protocol: each task's 50 variations once.

Observations are each task's own 39 numbers (Meta-World MT1 layout, goal visible);
which task is running is not in them, it is in ``instruction`` (read by
:class:`~pfrl_gym.wrappers.InstructionWrapper` at every reset). The observation
space's bounds are the union of the tasks' bounds.

Sub-envs are built on first use: an env whose resets stay on one task (a PF-GRPO group
member) builds one MuJoCo model, not ten.

``start_tasks`` narrows the resets to some of the tasks while everything a policy reads stays
the whole benchmark's (observation bounds, instructions): online adaptation to one held-out
MT10 task from a policy trained on all ten (issue #19) is
``gym.make("pfrl_gym/MetaWorld-MT10-v3", start_tasks=["door-open-v3"])``, whose 50 starts are
that task's variations and which loads the MT10 policy unchanged.
"""

from __future__ import annotations

import functools
from collections.abc import Sequence
from typing import Any, Literal

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from pfrl_gym.envs.metaworld import (
    METAWORLD_INSTRUCTIONS,
    NUM_VARIATIONS,
    MetaWorldEnv,
    check_task_name,
    reset_start,
)

__all__ = ["MetaWorldMultiTaskEnv", "task_observation_bounds"]


@functools.cache
def task_observation_bounds(
    task_name: str, benchmark_seed: int = 0, relative_positions: bool = False
) -> tuple[np.ndarray, np.ndarray]:
    """``(low, high)`` of one task's observation space (cached per process; builds one throw-away env)."""
    env = MetaWorldEnv(task_name, benchmark_seed=benchmark_seed, relative_positions=relative_positions)
    try:
        return env.observation_space.low.copy(), env.observation_space.high.copy()
    finally:
        env.close()


def _task_list(names: Sequence[str], what: str, known: Sequence[str] | None = None) -> tuple[str, ...]:
    """``names`` as a tuple, checked to be a non-empty list of Meta-World task names without repeats.

    :param what: the argument's name, for the messages.
    :param known: the names allowed (``None``: every Meta-World task).
    """
    if isinstance(names, str) or len(names) == 0:
        raise ValueError(
            f"{what} must be a non-empty list of Meta-World task names, got {names!r}; "
            "e.g. pfrl_gym.envs.metaworld.MT10_TASKS"
        )
    if known is None:
        for name in names:
            check_task_name(name)
    else:
        unknown = [name for name in names if name not in known]
        if unknown:
            raise ValueError(f"{what} {unknown} are not among this env's tasks {list(known)}")
    if len(set(names)) != len(names):
        raise ValueError(f"{what} must not repeat a task, got {list(names)}")
    return tuple(names)


class MetaWorldMultiTaskEnv(gym.Env):
    """Several Meta-World v3 tasks behind one env; ``task_name`` and ``instruction`` follow the current task.

    :param tasks: Meta-World v3 task names (default: none; the registered ids pass MT10's or MT50's).
    :param reward_type: ``"dense"`` (Meta-World's hand-shaped reward of the current task) or ``"sparse"``.
    :param terminate_on_success: end the episode on the first success.
    :param benchmark_seed: seed of every task's 50 variations; the same for all envs of a run.
    :param relative_positions: append goal - hand, object - hand and goal - object to every
        observation (:class:`~pfrl_gym.envs.metaworld.MetaWorldEnv`).
    :param start_tasks: the tasks resets draw from (default: all of ``tasks``); start ``k`` is
        variation ``k // len(start_tasks)`` of ``start_tasks[k % len(start_tasks)]``. The
        observation space stays that of all ``tasks``, so a policy trained on them loads.
    :param render_mode: ``None`` or ``"rgb_array"`` (see :class:`~pfrl_gym.envs.metaworld.MetaWorldEnv`).
    :param camera_name: MuJoCo camera for rendering.
    :param width: rendered image width.
    :param height: rendered image height.
    """

    metadata = MetaWorldEnv.metadata

    def __init__(
        self,
        tasks: Sequence[str] = (),
        reward_type: Literal["dense", "sparse"] = "dense",
        terminate_on_success: bool = True,
        benchmark_seed: int = 0,
        relative_positions: bool = False,
        start_tasks: Sequence[str] | None = None,
        render_mode: str | None = None,
        camera_name: str | None = None,
        width: int = 480,
        height: int = 480,
    ):
        self.tasks = _task_list(tasks, "tasks")
        self.n_tasks = len(self.tasks)
        self.start_tasks = self.tasks if start_tasks is None else _task_list(start_tasks, "start_tasks", self.tasks)
        self.num_variations = len(self.start_tasks) * NUM_VARIATIONS
        self.render_mode = render_mode
        self._env_kwargs: dict[str, Any] = dict(
            reward_type=reward_type,
            terminate_on_success=terminate_on_success,
            benchmark_seed=benchmark_seed,
            relative_positions=relative_positions,
            render_mode=render_mode,
            camera_name=camera_name,
            width=width,
            height=height,
        )
        self._envs: dict[str, MetaWorldEnv] = {}
        self._current: MetaWorldEnv | None = None
        self.task_name = self.start_tasks[0]
        self.instruction = METAWORLD_INSTRUCTIONS[self.task_name]
        self.task_idx: int | None = None
        first = self._sub_env(self.task_name)  # checks the kwargs now, not at the first reset
        self.max_episode_steps = first.max_episode_steps
        bounds = [task_observation_bounds(name, int(benchmark_seed), bool(relative_positions)) for name in self.tasks]
        lows, highs = zip(*bounds, strict=True)
        self.observation_space = spaces.Box(np.min(lows, axis=0), np.max(highs, axis=0), dtype=np.float32)
        self.action_space = first.action_space

    def start(self, task_idx: int) -> tuple[str, int]:
        """``(task name, variation)`` of start ``task_idx`` (``0 <= task_idx < num_variations``)."""
        n_starts = len(self.start_tasks)
        return self.start_tasks[task_idx % n_starts], task_idx // n_starts

    def _sub_env(self, task_name: str) -> MetaWorldEnv:
        if task_name not in self._envs:
            self._envs[task_name] = MetaWorldEnv(task_name, **self._env_kwargs)
        return self._envs[task_name]

    def reset(
        self, *, seed: int | None = None, options: dict[str, Any] | None = None
    ) -> tuple[np.ndarray, dict[str, Any]]:
        super().reset(seed=seed)
        task_idx = reset_start(seed, options, self.num_variations, self.np_random)
        task_name, variation = self.start(task_idx)
        self._current = self._sub_env(task_name)
        self.task_name, self.instruction, self.task_idx = task_name, METAWORLD_INSTRUCTIONS[task_name], task_idx
        observation, info = self._current.reset(options={"task_idx": variation})
        info.update(task_idx=task_idx, task=task_name, variation=variation)
        return observation, info

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        if self._current is None:
            raise RuntimeError("call reset() before step()")
        observation, reward, terminated, truncated, info = self._current.step(action)
        info["task_idx"] = self.task_idx
        info["task"] = self.task_name
        return observation, reward, terminated, truncated, info

    def render(self) -> np.ndarray | None:
        if self._current is None:
            return None
        return self._current.render()

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()
        self._current = None
