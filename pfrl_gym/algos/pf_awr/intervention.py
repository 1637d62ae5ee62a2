"""Expert takeover: scripted corrections of stalled rollouts, the simulated counterpart of human interventions.

The paper's real-robot recipe keeps human corrections as training data. :class:`ExpertTakeover`
plays that person for :class:`~pfrl_gym.algos.pf_awr.PFAWROnline`: for a failed rollout it finds
where the policy stalled, the step whose Progress-Field value towards the task prototype is
highest (after it the policy made no progress the field can see), replays the policy's env actions
up to there from the same reset seed, and lets the env's registered scripted expert finish the
episode. The correction (policy prefix, expert suffix) joins the dataset as source ``"intervention"``.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import TYPE_CHECKING, Any

import gymnasium as gym
import numpy as np

from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.envs.experts import make_expert
from pfrl_gym.wrappers.success import read_success

if TYPE_CHECKING:
    from pfrl_gym.algos.pf_awr.online import PFAWROnline

__all__ = ["ExpertTakeover", "stall_step"]


def stall_step(values: np.ndarray | None) -> int:
    """The env step to take over at: the first maximum of ``V_bar(o_t, prototype)``; 0 without a prototype."""
    return 0 if values is None else int(np.argmax(values))


class ExpertTakeover:
    """An :data:`~pfrl_gym.algos.pf_awr.online.Intervention` hook: the scripted expert finishes stalled rollouts.

    The expert must act from the current state (a state-feedback controller, as the
    PointReach and Meta-World experts are): it is reset on the takeover state.

    :param env_kwargs: ``gym.make`` arguments of the replay envs (the rollout envs' own).
    :param noise: Gaussian action-noise std of the expert.
    :param max_per_iteration: corrections per iteration at most (the first failures); ``None``: all.
    :param seed: seed of the expert's noise.
    """

    def __init__(
        self,
        env_kwargs: dict[str, Any] | None = None,
        noise: float = 0.0,
        max_per_iteration: int | None = None,
        seed: int = 0,
    ):
        if max_per_iteration is not None and max_per_iteration < 0:
            raise ValueError(f"max_per_iteration must be >= 0 or None, got {max_per_iteration}")
        self.env_kwargs = dict(env_kwargs or {})
        self.noise = float(noise)
        self.max_per_iteration = max_per_iteration
        self.seed = int(seed)
        self._envs: dict[str, gym.Env] = {}

    def __call__(self, model: PFAWROnline, failures: Sequence[Trajectory]) -> list[Trajectory]:
        chosen = list(failures)[: self.max_per_iteration]
        if not chosen:
            return []
        values = model.progress_values(chosen)
        corrections = [self.correct(rollout, stall_step(v)) for rollout, v in zip(chosen, values, strict=True)]
        # a rollout that progressed until its time limit leaves the expert no step: nothing to correct
        return [c for c in corrections if c.num_steps > c.info["takeover_step"]]

    def correct(self, rollout: Trajectory, takeover_step: int) -> Trajectory:
        """Replay ``rollout``'s first ``takeover_step`` env actions, then let the expert act until the episode ends.

        :raises ValueError: when the rollout lacks ``info["env_id"]``/``info["seed"]`` or its replay
            diverges (the env does not reset and step reproducibly).
        """
        if "env_id" not in rollout.info or "seed" not in rollout.info:
            raise ValueError("an expert takeover replays a rollout: it needs info['env_id'] and info['seed']")
        if not 0 <= takeover_step <= rollout.num_steps:
            raise ValueError(f"takeover_step must be in [0, {rollout.num_steps}], got {takeover_step}")
        env = self._env(rollout.info["env_id"])
        observation, info = env.reset(seed=int(rollout.info["seed"]))
        observations, actions = [np.asarray(observation, dtype=np.float32)], []
        terminated = truncated = success = False
        for t in range(takeover_step):
            observation, _, terminated, truncated, info = env.step(rollout.actions[t])
            observations.append(np.asarray(observation, dtype=np.float32))
            actions.append(rollout.actions[t])
            success = success or read_success(info)
        if not np.allclose(observations[-1], rollout.observations[takeover_step], atol=1e-5):
            raise ValueError(
                f"replaying the rollout of {rollout.info['env_id']} (seed {rollout.info['seed']}) reached a different "
                f"state at step {takeover_step}; the env must reset(seed=...) and step deterministically for takeovers"
            )
        expert = make_expert(env, noise=self.noise, seed=self.seed + int(rollout.info["seed"]))
        expert.reset(observation, info)
        while not (terminated or truncated):
            action = expert.act(observation)
            observation, _, terminated, truncated, info = env.step(action)
            observations.append(np.asarray(observation, dtype=np.float32))
            actions.append(action)
            success = success or read_success(info)
        details = {**rollout.info, "source": "intervention", "takeover_step": takeover_step}
        return Trajectory(
            np.stack(observations), success, rollout.task, np.stack(actions), rollout.instruction, details
        )

    def _env(self, env_id: str) -> gym.Env:
        if env_id not in self._envs:
            self._envs[env_id] = gym.make(env_id, **self.env_kwargs)
        return self._envs[env_id]

    def close(self) -> None:
        for env in self._envs.values():
            env.close()
        self._envs.clear()
