"""ALOHA bimanual tasks: scripted-expert success, episode lengths, and control steps/s on one core.

Runs each task's scripted expert (``make_expert(env, noise, seed)``) once per reset seed
at each noise level, terminating on success, and a uniform random policy as a floor;
then times control steps (50 Hz, 10 physics substeps each) pinned to one CPU core.
Writes ``benchmarks/bimanual.md``::

    python benchmarks/bench_bimanual.py
    python benchmarks/bench_bimanual.py --seeds 10 --noises 0
"""

from __future__ import annotations

import argparse
import os
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402

import pfrl_gym  # noqa: E402, F401  (registers the package's envs and experts)
from pfrl_gym.envs import make_expert  # noqa: E402
from pfrl_gym.envs.aloha import ALOHA_HORIZON, ALOHA_INSERTION_ID, ALOHA_TRANSFER_CUBE_ID, register_aloha_envs  # noqa: E402

TARGETS = {ALOHA_TRANSFER_CUBE_ID: 0.95, ALOHA_INSERTION_ID: 0.85}  # success aims at noise 0


def run_episodes(env_id: str, seeds: int, noise: float | None) -> dict[str, float]:
    """Success rate and lengths over reset seeds 0..seeds-1; ``noise=None`` runs the random policy."""
    env = gym.make(env_id)
    env.action_space.seed(0)
    successes, lengths, best_stages = [], [], []
    for seed in range(seeds):
        obs, info = env.reset(seed=seed)
        expert = None if noise is None else make_expert(env, noise=noise, seed=seed)
        if expert is not None:
            expert.reset(obs, info)
        terminated = truncated = False
        steps, best = 0, 0
        while not (terminated or truncated):
            action = env.action_space.sample() if expert is None else expert.act(obs)
            obs, _, terminated, truncated, info = env.step(action)
            steps, best = steps + 1, max(best, info["stage"])
        successes.append(info["is_success"])
        lengths.append(steps)
        best_stages.append(best)
    env.close()
    successes, lengths = np.array(successes), np.array(lengths)
    success_lengths = lengths[successes] if successes.any() else np.array([np.nan])
    return {
        "success": float(successes.mean()),
        "length": float(lengths.mean()),
        "success_length_mean": float(np.mean(success_lengths)),
        "success_length_min": float(np.min(success_lengths)),
        "success_length_max": float(np.max(success_lengths)),
        "mean_best_stage": float(np.mean(best_stages)),
    }


def steps_per_second(env_id: str, num_steps: int, with_expert: bool, repeats: int) -> float:
    """Best-of-``repeats`` control steps/s of ``gym.make(env_id)`` (random actions, or the expert's)."""
    env = gym.make(env_id, terminate_on_success=False)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(num_steps, env.action_space.shape[0]))
    actions = actions.astype(np.float32)
    best = 0.0
    for _ in range(repeats):
        obs, info = env.reset(seed=0)
        expert = make_expert(env, noise=0.0, seed=0) if with_expert else None
        if expert is not None:
            expert.reset(obs, info)
        start = time.perf_counter()
        for action in actions:
            obs, _, terminated, truncated, info = env.step(expert.act(obs) if expert is not None else action)
            if terminated or truncated:
                obs, info = env.reset(seed=0)
                if expert is not None:
                    expert.reset(obs, info)
        best = max(best, num_steps / (time.perf_counter() - start))
    env.close()
    return best


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--seeds", type=int, default=50, help="reset seeds per task and noise level")
    parser.add_argument("--noises", nargs="+", type=float, default=[0.0, 0.1, 0.2, 0.3])
    parser.add_argument("--random-seeds", type=int, default=20, help="episodes of the random policy per task")
    parser.add_argument("--speed-steps", type=int, default=3000)
    parser.add_argument("--out", default="bimanual.md", help="file name under benchmarks/")
    args = parser.parse_args()
    register_aloha_envs()
    os.sched_setaffinity(0, {0})  # one core, for the steps/s
    load_before = ", ".join(f"{x:.2f}" for x in os.getloadavg())

    success_rows, length_rows = [], []
    for env_id in (ALOHA_TRANSFER_CUBE_ID, ALOHA_INSERTION_ID):
        cells = []
        for noise in args.noises:
            result = run_episodes(env_id, args.seeds, noise)
            print(f"{env_id} noise={noise:g}: {result}", flush=True)
            cells.append(f"{result['success']:.2f} ({result['length']:.0f})")
            if noise == 0:
                length_rows.append(
                    f"| {env_id} | {result['success_length_mean']:.1f} | {result['success_length_min']:.0f} | "
                    f"{result['success_length_max']:.0f} | {ALOHA_HORIZON} |"
                )
        random = run_episodes(env_id, args.random_seeds, None)
        print(f"{env_id} random policy: {random}", flush=True)
        target = f"{TARGETS[env_id]:.2f}"
        success_rows.append(
            f"| {env_id} | "
            + " | ".join(cells)
            + f" | {random['success']:.2f} ({random['mean_best_stage']:.2f}) | {target} |"
        )

    speed_rows = []
    for env_id in (ALOHA_TRANSFER_CUBE_ID, ALOHA_INSERTION_ID):
        for with_expert in (False, True):
            rate = steps_per_second(env_id, args.speed_steps, with_expert, repeats=3)
            label = "scripted expert + env.step" if with_expert else "env.step (random actions)"
            print(f"{env_id} {label}: {rate:.0f} steps/s", flush=True)
            speed_rows.append(f"| {env_id} | {label} | {rate:.0f} |")

    noise_header = " | ".join(f"noise {noise:g}" for noise in args.noises)
    body = "\n".join(
        [
            f"One CPU core (`os.sched_setaffinity(0, {{0}})`); load average at the start: {load_before}.",
            "",
            f"## Scripted-expert success over reset seeds 0..{args.seeds - 1}",
            "",
            "`make_expert(env, noise, seed)` on `gym.make(env_id)` (terminating on success, "
            f"horizon {ALOHA_HORIZON}); cells: success rate (mean episode length). The random column is a "
            f"uniform random policy over {args.random_seeds} seeds: success rate (mean best stage, 0-4).",
            "",
            f"| env | {noise_header} | random | aim at noise 0 |",
            "| --- | " + " | ".join("---" for _ in args.noises) + " | --- | --- |",
            *success_rows,
            "",
            "## Episode lengths of the successful expert episodes at noise 0 (control steps, 50 Hz)",
            "",
            "| env | mean | min | max | horizon |",
            "| --- | --- | --- | --- | --- |",
            *length_rows,
            "",
            f"## Control steps/s on one core ({args.speed_steps} steps via `gym.make` wrappers, best of 3; aim >= 400)",
            "",
            "| env | loop | steps/s |",
            "| --- | --- | --- |",
            *speed_rows,
        ]
    )
    write_report(args.out, "ALOHA bimanual tasks: scripted experts and step speed", body)


if __name__ == "__main__":
    main()
