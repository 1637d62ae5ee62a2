"""Shared fixtures: scripted PointReach demonstrations made in milliseconds."""

from __future__ import annotations

import dataclasses
from pathlib import Path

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


def instructed_bc_checkpoint(demos: list[Trajectory], path: Path, steps: int, **kwargs) -> str:
    """Train BC (``PFAWR(beta=None)``) on instruction-conditioned PointReach at H = 2 for ``steps`` and save it.

    ``kwargs`` override the small test configuration (e.g. ``pf_updates_per_step=1`` trains the field too).
    """
    from pfrl_gym.algos.pf_awr import PFAWR
    from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
    from pfrl_gym.wrappers.instruction import InstructionWrapper

    env = ActionChunkWrapper(InstructionWrapper(gym.make(POINT_REACH)), 2)
    demos = [dataclasses.replace(t, instruction="reach the goal") for t in demos]
    config = dict(batch_size=64, policy_kwargs=dict(trunk="mlp", d_model=16, mlp_hidden=(32, 32)), seed=0)
    bc = PFAWR("ChunkedPolicy", env, demos, beta=None, field_kwargs=dict(hidden_dim=32), **{**config, **kwargs})
    bc.learn(steps, log_interval=0).save(path)
    return str(path)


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
