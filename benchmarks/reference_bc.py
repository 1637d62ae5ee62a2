"""The plain reference imitation learner of benchmarks/imitation.md (issue #15); not part of the library.

A deliberately simple learner that the library's BC must match: a 2-layer 512-wide ReLU MLP on
observations standardised by the dataset's mean / std (plus a one-hot of the task for multi-task
envs), mean squared error on ``H``-step action chunks (the last action repeated past the episode's
end), Adam at 1e-3, batch 256, steps sampled uniformly over all demonstration steps, chunks
executed open loop. Nothing from ``pfrl_gym.algos`` is used, so it is an independent check.

    python benchmarks/reference_bc.py --dataset DIR --env pfrl_gym/MetaWorld-assembly-v3 [--seed 0]
"""

from __future__ import annotations

import argparse
import time
from collections.abc import Sequence
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
import torch as th
from torch import nn

import pfrl_gym  # noqa: F401  (registers the envs)
from pfrl_gym.data import load_demos
from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.wrappers import ActionChunkWrapper
from pfrl_gym.wrappers.success import read_success

__all__ = ["ReferencePolicy", "train_reference", "evaluate_reference"]


@dataclass
class ReferencePolicy:
    """The trained MLP with its input statistics and the task list of its one-hot."""

    net: nn.Module
    mean: np.ndarray
    std: np.ndarray
    tasks: list[str]
    chunk_size: int

    def act(self, observation: np.ndarray, task: str) -> np.ndarray:
        with th.no_grad():
            x = th.as_tensor(self._inputs(observation[None], [task]))
            return self.net(x)[0].numpy()

    def _inputs(self, observations: np.ndarray, tasks: Sequence[str]) -> np.ndarray:
        x = (observations - self.mean) / self.std
        if len(self.tasks) > 1:
            one_hot = np.zeros((len(x), len(self.tasks)), dtype=np.float32)
            one_hot[np.arange(len(x)), [self.tasks.index(t) for t in tasks]] = 1.0
            x = np.concatenate([x, one_hot], axis=1)
        return x.astype(np.float32)


def _chunks(trajectory: Trajectory, chunk_size: int) -> np.ndarray:
    """``(T, H * A)``: the actions ``a_t .. a_{t+H-1}`` of every step, the last action repeated."""
    actions = trajectory.actions
    index = np.minimum(np.arange(len(actions))[:, None] + np.arange(chunk_size)[None], len(actions) - 1)
    return actions[index].reshape(len(actions), -1)


def train_reference(
    trajectories: Sequence[Trajectory], chunk_size: int = 5, steps: int = 5000, seed: int = 0
) -> ReferencePolicy:
    """Fit the reference MLP to every step of ``trajectories`` (successes and failures alike)."""
    th.manual_seed(seed)
    rng = np.random.default_rng(seed)
    observations = np.concatenate([t.observations[:-1] for t in trajectories]).astype(np.float32)
    targets = np.concatenate([_chunks(t, chunk_size) for t in trajectories]).astype(np.float32)
    step_tasks = [t.task for t in trajectories for _ in range(len(t.actions))]
    tasks = sorted(set(step_tasks))
    mean, std = observations.mean(axis=0), observations.std(axis=0) + 1e-6
    policy = ReferencePolicy(nn.Module(), mean, std, tasks, chunk_size)
    inputs = th.as_tensor(policy._inputs(observations, step_tasks))
    targets_t = th.as_tensor(targets)
    policy.net = nn.Sequential(
        nn.Linear(inputs.shape[1], 512), nn.ReLU(), nn.Linear(512, 512), nn.ReLU(), nn.Linear(512, targets.shape[1])
    )
    optimizer = th.optim.Adam(policy.net.parameters(), lr=1e-3)
    for _ in range(steps):
        index = th.as_tensor(rng.integers(0, len(inputs), size=256))
        loss = ((policy.net(inputs[index]) - targets_t[index]) ** 2).mean()
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
    return policy


def evaluate_reference(
    policy: ReferencePolicy, env_id: str, seeds: Sequence[int], env_kwargs: dict | None = None
) -> tuple[np.ndarray, list[str]]:
    """Success of one open-loop-chunked episode per reset seed, and each episode's task."""
    env = ActionChunkWrapper(gym.make(env_id, **(env_kwargs or {})), policy.chunk_size)
    low, high = env.action_space.low, env.action_space.high
    successes, tasks = [], []
    try:
        for seed in seeds:
            observation, _ = env.reset(seed=int(seed))
            task = getattr(env.unwrapped, "task_name", policy.tasks[0])
            if task not in policy.tasks:
                task = policy.tasks[0]  # a single-task env may name its task differently from the demos
            tasks.append(task)
            success, done = False, False
            while not done:
                action = np.clip(policy.act(np.asarray(observation, dtype=np.float32), task), low, high)
                observation, _, terminated, truncated, info = env.step(action)
                success = success or read_success(info)
                done = terminated or truncated
            successes.append(success)
    finally:
        env.close()
    return np.asarray(successes, dtype=bool), tasks


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--dataset", required=True)
    parser.add_argument("--env", required=True)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--steps", type=int, default=5000)
    parser.add_argument("--chunk-size", type=int, default=5)
    parser.add_argument("--episodes", type=int, default=50)
    args = parser.parse_args()
    th.set_num_threads(1)
    start = time.perf_counter()
    policy = train_reference(load_demos(args.dataset), args.chunk_size, args.steps, args.seed)
    seconds = time.perf_counter() - start
    success, _ = evaluate_reference(policy, args.env, range(args.episodes))
    print(f"reference learner: success {success.mean():.2f} over {len(success)} episodes, training {seconds:.0f} s")


if __name__ == "__main__":
    main()
