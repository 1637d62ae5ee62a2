"""Scripted experts and their registry.

Every env family that ships demonstrations registers a factory here, so that
``collect_demos`` and ``pfrl-zoo collect`` find an expert from an env id alone::

    expert = make_expert(env, noise=0.3, seed=0)
    obs, info = env.reset(seed=0)
    expert.reset(obs, info)
    action = expert.act(obs)

An expert acts on the *raw* observation of the unwrapped env family (before any
instruction or chunk wrapper). The noise knob adds Gaussian noise
``N(0, noise^2)`` to every action and clips the result to the action space, so
one dataset can mix good and poor trajectories (the paper trains its field on
both).
"""

from __future__ import annotations

import fnmatch
from collections.abc import Callable
from typing import Protocol

import gymnasium as gym
import numpy as np

__all__ = ["ScriptedExpert", "NoisyExpert", "register_expert", "make_expert", "registered_expert_patterns"]


class ScriptedExpert(Protocol):
    """A deterministic controller for one env instance."""

    def reset(self, observation: np.ndarray, info: dict) -> None:
        """Called after every ``env.reset``; experts with waypoints plan here."""

    def act(self, observation: np.ndarray) -> np.ndarray:
        """The noiseless expert action for ``observation``."""


ExpertFactory = Callable[[gym.Env], ScriptedExpert]
_EXPERT_FACTORIES: dict[str, ExpertFactory] = {}


def register_expert(env_id_pattern: str, factory: ExpertFactory) -> None:
    """Register ``factory(env) -> ScriptedExpert`` for env ids matching a glob pattern."""
    _EXPERT_FACTORIES[env_id_pattern] = factory


def registered_expert_patterns() -> list[str]:
    return sorted(_EXPERT_FACTORIES)


class NoisyExpert:
    """Adds clipped Gaussian action noise to a scripted expert."""

    def __init__(self, expert: ScriptedExpert, action_space: gym.spaces.Box, noise: float, seed: int | None):
        if noise < 0:
            raise ValueError(f"expert noise must be >= 0, got {noise}")
        self.expert = expert
        self.action_space = action_space
        self.noise = float(noise)
        self.rng = np.random.default_rng(seed)

    def reset(self, observation: np.ndarray, info: dict) -> None:
        self.expert.reset(observation, info)

    def act(self, observation: np.ndarray) -> np.ndarray:
        action = np.asarray(self.expert.act(observation), dtype=np.float32)
        if self.noise > 0:
            action = action + self.rng.normal(0.0, self.noise, size=action.shape).astype(np.float32)
        return np.clip(action, self.action_space.low, self.action_space.high).astype(np.float32)


def make_expert(env: gym.Env, noise: float = 0.0, seed: int | None = None) -> NoisyExpert:
    """The registered scripted expert for ``env`` (matched on ``env.spec.id``)."""
    env_id = env.spec.id if env.spec is not None else ""
    for pattern, factory in _EXPERT_FACTORIES.items():
        if fnmatch.fnmatchcase(env_id, pattern):
            return NoisyExpert(factory(env), env.action_space, noise, seed)
    raise ValueError(
        f"no scripted expert is registered for env id {env_id!r}; registered patterns: "
        f"{registered_expert_patterns()}. Register one with pfrl_gym.envs.register_expert(pattern, factory)."
    )
