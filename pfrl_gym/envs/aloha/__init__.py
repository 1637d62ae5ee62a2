"""ALOHA bimanual tasks (ACT's transfer-cube and insertion) with state observations and scripted experts.

::

    import gymnasium as gym
    import pfrl_gym  # registers the ids
    from pfrl_gym.envs import make_expert

    env = gym.make("pfrl_gym/AlohaTransferCube-v0")   # or "pfrl_gym/AlohaInsertion-v0"
    obs, info = env.reset(seed=0)                      # info["stage"] in 0..4, info["is_success"]
    expert = make_expert(env, noise=0.1, seed=0)
    expert.reset(obs, info)
    obs, reward, terminated, truncated, info = env.step(expert.act(obs))

The MuJoCo models come from the ``gym-aloha`` package (``pip install --no-deps gym-aloha``);
see :mod:`pfrl_gym.envs.aloha.tasks` for the observation and action layouts and
:mod:`pfrl_gym.envs.aloha.experts` for the scripted experts. Registration imports
neither MuJoCo nor ``gym-aloha``.
"""

from __future__ import annotations

import gymnasium as gym

__all__ = ["ALOHA_TRANSFER_CUBE_ID", "ALOHA_INSERTION_ID", "ALOHA_HORIZON", "register_aloha_envs"]

ALOHA_TRANSFER_CUBE_ID = "pfrl_gym/AlohaTransferCube-v0"
ALOHA_INSERTION_ID = "pfrl_gym/AlohaInsertion-v0"
ALOHA_HORIZON = 300
"""Control steps (6 s at 50 Hz) per episode; the experts succeed in about 150-180 steps at noise 0."""


def _transfer_cube_expert(env: gym.Env):
    from pfrl_gym.envs.aloha.experts import TransferCubeExpert

    return TransferCubeExpert(env)


def _insertion_expert(env: gym.Env):
    from pfrl_gym.envs.aloha.experts import InsertionExpert

    return InsertionExpert(env)


def register_aloha_envs() -> None:
    """Register ``pfrl_gym/AlohaTransferCube-v0`` and ``pfrl_gym/AlohaInsertion-v0`` and their experts (idempotent)."""
    from pfrl_gym.envs import _register
    from pfrl_gym.envs.experts import register_expert

    _register(ALOHA_TRANSFER_CUBE_ID, "pfrl_gym.envs.aloha.tasks:AlohaTransferCubeEnv", max_episode_steps=ALOHA_HORIZON)
    _register(ALOHA_INSERTION_ID, "pfrl_gym.envs.aloha.tasks:AlohaInsertionEnv", max_episode_steps=ALOHA_HORIZON)
    register_expert("pfrl_gym/AlohaTransferCube-v*", _transfer_cube_expert)
    register_expert("pfrl_gym/AlohaInsertion-v*", _insertion_expert)
