"""Meta-World scripted experts: success over the 50 task variations, and adapter step speed.

Runs each task's expert once on each of its 50 variations (``reset(options={"task_idx": k})``,
terminating on success) at each noise level, and times raw env steps of the pfrl_gym adapter
against the bare Meta-World env on one task. Writes ``benchmarks/metaworld_experts.md``::

    python benchmarks/bench_metaworld_experts.py
    python benchmarks/bench_metaworld_experts.py --tasks all --noises 0
"""

from __future__ import annotations

import argparse
import datetime
import os
import platform
import sys
import time
import warnings
from pathlib import Path

import gymnasium as gym
import numpy as np

import pfrl_gym  # noqa: F401  (registers the package's envs and experts)
from pfrl_gym.envs import make_expert
from pfrl_gym.envs.metaworld import (
    METAWORLD_TASKS,
    MetaWorldEnv,
    benchmark_tasks,
    metaworld_env_id,
    register_metaworld_envs,
)
from pfrl_gym.zoo.provenance import git_commit

DEFAULT_TASKS = ("reach-v3", "assembly-v3", "shelf-place-v3", "pick-place-wall-v3", "peg-insert-side-v3")


def expert_success(task_name: str, noise: float, seed: int = 0) -> tuple[float, float, float]:
    """Success rate, mean episode length and env steps/s of the expert over all variations."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(metaworld_env_id(task_name))
    expert = make_expert(env, noise=noise, seed=seed)
    successes, lengths = [], []
    start = time.perf_counter()
    for task_idx in range(env.unwrapped.num_variations):
        obs, info = env.reset(options={"task_idx": task_idx})
        expert.reset(obs, info)
        terminated = truncated = False
        steps = 0
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(expert.act(obs))
            steps += 1
        successes.append(info["is_success"])
        lengths.append(steps)
    elapsed = time.perf_counter() - start
    env.close()
    return float(np.mean(successes)), float(np.mean(lengths)), sum(lengths) / elapsed


def steps_per_second(step, reset, actions: np.ndarray, horizon: int) -> float:
    reset()
    start = time.perf_counter()
    for t, action in enumerate(actions):
        step(action)
        if (t + 1) % horizon == 0:
            reset()
    return len(actions) / (time.perf_counter() - start)


def adapter_overhead(task_name: str, num_steps: int, repeats: int = 5) -> dict[str, float]:
    """Best-of-``repeats`` random-action steps/s of the bare Meta-World env, the adapter, and gym.make."""
    from metaworld.env_dict import ALL_V3_ENVIRONMENTS

    actions = np.random.default_rng(0).uniform(-1, 1, size=(num_steps, 4)).astype(np.float32)
    task = benchmark_tasks(task_name, 0)[0]
    bare = ALL_V3_ENVIRONMENTS[task_name]()
    bare.set_task(task)
    adapter = MetaWorldEnv(task_name, terminate_on_success=False)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        made = gym.make(metaworld_env_id(task_name), terminate_on_success=False)
    horizon = bare.max_path_length
    candidates = {
        "bare Meta-World env (set_task once, step)": (bare.step, bare.reset),
        "MetaWorldEnv adapter": (adapter.step, lambda: adapter.reset(options={"task_idx": 0})),
        "gym.make adapter (+ TimeLimit, OrderEnforcing, checker)": (
            made.step,
            lambda: made.reset(options={"task_idx": 0}),
        ),
    }
    rates = {name: 0.0 for name in candidates}
    for _ in range(repeats):  # interleave, so load changes hit every candidate alike
        for name, (step, reset) in candidates.items():
            rates[name] = max(rates[name], steps_per_second(step, reset, actions, horizon))
    for env in (bare, adapter, made):
        env.close()
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--tasks", nargs="+", default=list(DEFAULT_TASKS), help="task names, or 'all'")
    parser.add_argument("--noises", nargs="+", type=float, default=[0.0, 0.3])
    parser.add_argument("--speed-task", default="reach-v3")
    parser.add_argument("--speed-steps", type=int, default=5000)
    parser.add_argument("--out", type=Path, default=Path(__file__).with_name("metaworld_experts.md"))
    args = parser.parse_args()
    tasks = list(METAWORLD_TASKS) if args.tasks == ["all"] else args.tasks
    register_metaworld_envs()

    rows = []
    for task_name in tasks:
        cells = []
        for noise in args.noises:
            rate, length, speed = expert_success(task_name, noise)
            cells.append(f"{rate:.2f} ({length:.0f} steps)")
            print(f"{task_name} noise={noise}: success {rate:.2f}, length {length:.0f}, {speed:.0f} steps/s")
        rows.append(f"| {task_name} | " + " | ".join(cells) + " |")
    rates = adapter_overhead(args.speed_task, args.speed_steps)
    bare_rate = next(iter(rates.values()))
    for name, rate in rates.items():
        print(f"{name}: {rate:.0f} steps/s ({rate / bare_rate:.3f} of bare)")

    noise_header = " | ".join(f"noise {noise:g}" for noise in args.noises)
    lines = [
        "# Meta-World v3 scripted experts and adapter speed",
        "",
        f"- command: `python {' '.join([Path(sys.argv[0]).as_posix(), *sys.argv[1:]])}`",
        f"- git commit: {git_commit()}",
        f"- machine: {platform.platform()}, {platform.machine()}, nproc={os.cpu_count()}",
        f"- date: {datetime.datetime.now().isoformat(timespec='seconds')}",
        "",
        "## Expert success over the 50 variations",
        "",
        "`metaworld.policies` expert via `make_expert(env, noise, seed=0)` (clipped Gaussian action noise),",
        "each variation once (`reset(options={'task_idx': k})`), terminating on success, benchmark_seed=0.",
        "Cells: success rate (mean episode length).",
        "",
        f"| task | {noise_header} |",
        "| --- | " + " | ".join("---" for _ in args.noises) + " |",
        *rows,
        "",
        f"## Raw steps/s on {args.speed_task} ({args.speed_steps} random-action steps, best of 5)",
        "",
        "| env | steps/s | relative to bare |",
        "| --- | --- | --- |",
        *(f"| {name} | {rate:.0f} | {rate / bare_rate:.3f} |" for name, rate in rates.items()),
        "",
    ]
    args.out.write_text("\n".join(lines))
    print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
