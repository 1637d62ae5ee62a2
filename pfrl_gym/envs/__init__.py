"""Environment registration: importing :mod:`pfrl_gym` registers every ``pfrl_gym/...`` id.

Registration is cheap: entry points are strings, so Meta-World, MuJoCo models and
gymnasium-robotics are imported only when an env is made.
"""

from __future__ import annotations

import gymnasium as gym

from pfrl_gym.envs.rendering import prefer_headless_gl

prefer_headless_gl()

from pfrl_gym.envs.experts import NoisyExpert, ScriptedExpert, make_expert, register_expert  # noqa: E402
from pfrl_gym.envs.point_reach import PointReachEnv, PointReachExpert  # noqa: E402

__all__ = [
    "PointReachEnv",
    "PointReachExpert",
    "ScriptedExpert",
    "NoisyExpert",
    "make_expert",
    "register_expert",
]

POINT_REACH_ID = "pfrl_gym/PointReach-v0"


def _register(env_id: str, entry_point: str, max_episode_steps: int | None = None, **kwargs) -> None:
    if env_id not in gym.registry:
        gym.register(id=env_id, entry_point=entry_point, max_episode_steps=max_episode_steps, kwargs=kwargs)


def register_envs() -> None:
    """Register all pfrl_gym env ids and their scripted experts (idempotent)."""
    _register(POINT_REACH_ID, "pfrl_gym.envs.point_reach:PointReachEnv", max_episode_steps=50)
    register_expert("pfrl_gym/PointReach-v*", PointReachExpert)
    from pfrl_gym.envs.metaworld import register_metaworld_envs

    register_metaworld_envs()
    from pfrl_gym.envs.aloha import register_aloha_envs

    register_aloha_envs()


register_envs()
