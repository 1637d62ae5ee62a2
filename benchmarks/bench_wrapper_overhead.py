"""ProgressRewardWrapper overhead: env steps/s raw vs wrapped, single env and the VecEnv form.

    python benchmarks/bench_wrapper_overhead.py [--env pfrl_gym/MetaWorld-reach-v3] [--steps 3000]

The field is frozen (``learn=False``; heads 256 and 512 wide) and has a prototype,
so every step pays the full value computation. Random actions. Writes
benchmarks/wrapper_overhead.md.
"""

from __future__ import annotations

import argparse
import time

import gymnasium as gym
import numpy as np
import torch
from _report import write_report
from stable_baselines3.common.vec_env import DummyVecEnv

import pfrl_gym  # noqa: F401
from pfrl_gym.data import Trajectory
from pfrl_gym.progress import ProgressField
from pfrl_gym.wrappers import ProgressRewardVecWrapper, ProgressRewardWrapper


def ready_field(env_id: str, task: str, hidden_dim: int) -> ProgressField:
    env = gym.make(env_id)
    obs, _ = env.reset(seed=0)
    observations = [obs]
    for _ in range(20):
        observations.append(env.step(env.action_space.sample())[0])
    field = ProgressField(feature_dim=len(obs), hidden_dim=hidden_dim, seed=0)
    field.add(Trajectory(np.array(observations), success=True, task=task))
    field.update(batch_size=32)  # one update: the prototype exists
    return field


def single_env_rate(env: gym.Env, steps: int) -> float:
    env.reset(seed=0)
    env.action_space.seed(0)
    start = time.perf_counter()
    for _ in range(steps):
        _, _, terminated, truncated, _ = env.step(env.action_space.sample())
        if terminated or truncated:
            env.reset()
    return steps / (time.perf_counter() - start)


def vec_env_rate(venv, steps: int) -> float:
    venv.reset()
    actions = np.random.default_rng(0).uniform(-1, 1, (steps, venv.num_envs) + venv.action_space.shape)
    start = time.perf_counter()
    for action in actions:
        venv.step(action.astype(np.float32))
    return steps * venv.num_envs / (time.perf_counter() - start)


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--env", default="pfrl_gym/MetaWorld-reach-v3")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--n-envs", type=int, default=8)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    torch.set_num_threads(1)
    task = gym.make(args.env).unwrapped.task_name

    def best_pair(raw_measure, wrapped_measure) -> tuple[float, float]:
        """Best rate of each over the repeats, raw and wrapped runs alternating (the machine's speed drifts)."""
        rates = [(raw_measure(), wrapped_measure()) for _ in range(args.repeats)]
        return max(r for r, _ in rates), max(w for _, w in rates)

    per_env = args.steps // args.n_envs
    rows = []
    for hidden_dim in (256, 512):
        field = ready_field(args.env, task, hidden_dim)
        raw, wrapped = best_pair(
            lambda: single_env_rate(gym.make(args.env), args.steps),
            lambda: single_env_rate(ProgressRewardWrapper(gym.make(args.env), field, learn=False), args.steps),  # noqa: B023
        )
        raw_vec, wrapped_vec = best_pair(
            lambda: vec_env_rate(DummyVecEnv([lambda: gym.make(args.env)] * args.n_envs), per_env),
            lambda: vec_env_rate(
                ProgressRewardVecWrapper(DummyVecEnv([lambda: gym.make(args.env)] * args.n_envs), field, learn=False),  # noqa: B023
                per_env,
            ),
        )
        rows += [
            f"| {hidden_dim} | single env | {raw:,.0f} | {wrapped:,.0f} | {100 * (raw / wrapped - 1):+.1f}% |",
            f"| {hidden_dim} | DummyVecEnv x {args.n_envs} (VecEnv form) | {raw_vec:,.0f} | {wrapped_vec:,.0f} | "
            f"{100 * (raw_vec / wrapped_vec - 1):+.1f}% |",
        ]
    body = f"""
Env `{args.env}`, random actions, frozen field (32-d, prototype goal; hidden 256 is the
wrapper's default for a field it creates, 512 the paper's), 1 torch
thread, best of {args.repeats} runs of {args.steps} env steps each, raw and wrapped runs alternating
(the raw rate is measured again beside each head width). Overhead = extra time per env step
relative to the raw env (issue #20's goal for the single env: under 30%).

| head width | form | raw steps/s | wrapped steps/s | overhead |
|---:|---|---:|---:|---:|
{chr(10).join(rows)}

Where the time goes: the wrapper embeds each new observation once (the previous step's
value is cached). The single env reads the field through a numpy copy of its head, one row at
a time (BLAS dot products, the LayerNorm affines and GELU's 1/2 folded into the weights) and
steps its bookkeeping on Python scalars (`ProgressShaper.step_one`); most of what remains is the
head's four 256x256 (or 512x512) matrix-vector products, whose weights the physics step pushes
out of the cache between calls. The VecEnv form evaluates all envs in one batched torch forward.
"""
    write_report("wrapper_overhead.md", "ProgressRewardWrapper overhead", body)


if __name__ == "__main__":
    main()
