"""Shared fixtures: scripted PointReach demonstrations made in milliseconds."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch
from stable_baselines3.common.logger import KVWriter

import pfrl_gym  # noqa: F401  (registers env ids)
from pfrl_gym.data import Trajectory
from pfrl_gym.envs import make_expert

POINT_REACH = "pfrl_gym/PointReach-v0"


@pytest.fixture(autouse=True, scope="session")
def _single_thread_torch():
    torch.set_num_threads(1)


def rollout_expert(env: gym.Env, noise: float, seed: int, task="point-reach") -> Trajectory:
    """One episode of the PointReach expert with action noise, as a Trajectory (obs and actions)."""
    expert = make_expert(env, noise=noise, seed=seed)
    obs, info = env.reset(seed=seed)
    expert.reset(obs, info)
    observations, actions, success = [obs], [], False
    while True:
        action = expert.act(obs)
        obs, _, terminated, truncated, info = env.step(action)
        observations.append(obs)
        actions.append(action)
        success = success or bool(info["is_success"])
        if terminated or truncated:
            return Trajectory(np.array(observations), success, task, actions=np.array(actions), info={"seed": seed})


@pytest.fixture(scope="session")
def point_reach_demos() -> list[Trajectory]:
    """60 expert episodes, half of them with heavy action noise (many of those fail)."""
    env = gym.make(POINT_REACH)
    return [rollout_expert(env, 0.0 if i % 2 == 0 else 3.0, seed=i) for i in range(60)]


class Recorder(KVWriter):
    """Keeps every dumped row of an SB3 logger."""

    def __init__(self):
        self.rows: list[dict] = []

    def write(self, key_values, key_excluded, step=0):
        self.rows.append(dict(key_values))

    def close(self):
        pass
