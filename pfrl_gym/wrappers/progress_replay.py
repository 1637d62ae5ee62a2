"""A replay buffer that scores every sampled transition with the Progress Field as it is now.

An off-policy learner keeps its transitions for a long time (SB3's SAC: a million steps, so
nothing is dropped in a typical goal-env run), but :class:`ProgressRewardWrapper` writes each
step's shaped reward ``r + scale (gamma V(ag', g) - V(ag, g) - 1)`` with the field of the moment
the step was taken. The field learns online from the same episodes, so most of the buffer holds
potentials of fields that no longer exist: early steps carry the untrained field's values, and
one transition's target disagrees with its neighbour's, made a few thousand steps later. The
shaping is potential-based only for one fixed potential (module docstring of
:mod:`pfrl_gym.wrappers.progress_reward`); a mixture of stale ones is noise in the critic's target.

:class:`ProgressReplayBuffer` is SB3's ``HerReplayBuffer`` whose *real* transitions are also
re-scored at sampling time, through the wrapper's ``compute_reward`` for their own goal, like
the relabelled ones already are for their new goal. So every reward the critic sees comes from
the current field (its target head). ``n_sampled_goal=0`` gives no hindsight relabelling at all:
the plain replay of a SAC user, with fresh shaping::

    env = ProgressRewardWrapper(gym.make("PointMaze_UMaze-v3", continuing_task=False), gamma=0.99)
    model = SAC("MultiInputPolicy", env, replay_buffer_class=ProgressReplayBuffer,
                replay_buffer_kwargs=dict(n_sampled_goal=0))

The env reward part is the env's own ``compute_reward`` for the stored goal, which for a
gymnasium-robotics env is the reward the step gave. The infos are always kept
(``copy_info_dict=True``): ``compute_reward`` needs the achieved goal before each step, which the
wrapper writes into them.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from stable_baselines3.common.type_aliases import DictReplayBufferSamples
from stable_baselines3.common.vec_env import VecNormalize
from stable_baselines3.her import HerReplayBuffer

__all__ = ["ProgressReplayBuffer"]


class ProgressReplayBuffer(HerReplayBuffer):
    """``HerReplayBuffer`` that re-scores real transitions with the env's ``compute_reward`` when sampled.

    Use it with an env wrapped in :class:`~pfrl_gym.wrappers.ProgressRewardWrapper` (or
    :class:`~pfrl_gym.wrappers.ProgressRewardVecWrapper`): SB3 hands the algorithm's env to a
    ``HerReplayBuffer`` subclass, and the wrapper's ``compute_reward`` shapes with its current
    field. The arguments are ``HerReplayBuffer``'s; ``n_sampled_goal`` (default 4, ``future``
    goals, as HER) may be 0 for no relabelling. ``copy_info_dict`` is always on.
    """

    def __init__(self, *args: Any, copy_info_dict: bool = True, **kwargs: Any):
        if not copy_info_dict:
            raise ValueError(
                "ProgressReplayBuffer keeps the infos (compute_reward reads the achieved goal before each step "
                "from them); leave copy_info_dict at True"
            )
        super().__init__(*args, copy_info_dict=True, **kwargs)

    def _get_real_samples(
        self,
        batch_indices: np.ndarray,
        env_indices: np.ndarray,
        env: VecNormalize | None = None,
    ) -> DictReplayBufferSamples:
        """The stored transitions, their rewards recomputed for their own goal by the current field."""
        samples = super()._get_real_samples(batch_indices, env_indices, env)
        if len(batch_indices) == 0:
            return samples
        assert self.env is not None, "ProgressReplayBuffer needs the algorithm's env (SB3 passes it to HER buffers)"
        (rewards,) = self.env.env_method(
            "compute_reward",
            self.next_observations["achieved_goal"][batch_indices, env_indices],
            self.observations["desired_goal"][batch_indices, env_indices],
            self.infos[batch_indices, env_indices],
            indices=[0],
        )
        rewards = np.asarray(rewards, dtype=np.float32).reshape(-1, 1)
        return samples._replace(rewards=self.to_torch(self._normalize_reward(rewards, env)))
