"""Group rollouts (PF-GRPO's rollout phase): env steps/s of ``GroupRolloutEnv.collect_episodes``.

A uniform-random policy (numpy, no network) isolates the rollout machinery. Each row
compares ``collect_episodes`` with a plain loop over the *same* member envs (reset
with the group seed, step one env at a time until its episode ends), so the ratio
is the cost of batching, masking and recording. The last table probes whether
stepping the member envs in 2 worker processes would pay on this machine. Writes
``benchmarks/group_rollouts.md``::

    python benchmarks/bench_groups.py
    python benchmarks/bench_groups.py --iterations 1 --no-metaworld --output /tmp/group_rollouts.md
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import os
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402

import pfrl_gym  # noqa: E402, F401  (registers the package's envs)
from pfrl_gym.algos.groups import GroupRolloutEnv, make_group_vec_env  # noqa: E402

POINT_REACH = "pfrl_gym/PointReach-v0"
METAWORLD_REACH = "pfrl_gym/MetaWorld-reach-v3"


def random_policy(action_dim: int, seed: int = 0):
    rng = np.random.default_rng(seed)

    def policy_fn(obs):
        n = len(obs["state"]) if isinstance(obs, dict) else len(obs)
        return rng.uniform(-1.0, 1.0, (n, action_dim)).astype(np.float32), np.zeros(n, np.float32), None

    return policy_fn


def plain_loop(venv: GroupRolloutEnv, iteration: int, rng: np.random.Generator) -> int:
    """One episode per member env, one env at a time, no batching: the floor of the env cost."""
    steps = 0
    for j, env in enumerate(venv.envs):
        env.reset(seed=int(venv.iteration_seeds(iteration)[j // venv.group_size]))
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(rng.uniform(-1.0, 1.0, venv.action_dim).astype(np.float32))
            steps += info.get("chunk_steps", 1)
            done = terminated or truncated
    return steps


def time_collect(venv: GroupRolloutEnv, iterations: int) -> tuple[float, float, float]:
    """Best-of-``iterations`` steps/s of collect_episodes and of the plain loop, and the mean length."""
    policy_fn = random_policy(venv.action_dim)
    rng = np.random.default_rng(0)
    collect, plain, lengths = [], [], []
    for iteration in range(iterations):
        start = time.perf_counter()
        _, stats = venv.collect_episodes(policy_fn, iteration)
        collect.append(stats.total_env_steps / (time.perf_counter() - start))
        lengths.append(stats.mean_episode_length)
        start = time.perf_counter()
        steps = plain_loop(venv, iteration, rng)
        plain.append(steps / (time.perf_counter() - start))
    return max(collect), max(plain), float(np.mean(lengths))


def _worker(conn, env_id: str, n_envs: int, env_kwargs: dict) -> None:
    import gymnasium as gym

    envs = [gym.make(env_id, **env_kwargs) for _ in range(n_envs)]
    while True:
        command, data = conn.recv()
        if command == "reset":
            conn.send(np.stack([env.reset(seed=int(seed))[0] for env, seed in zip(envs, data, strict=True)]))
        elif command == "step":
            conn.send(np.stack([env.step(action)[0] for env, action in zip(envs, data, strict=True)]))
        else:
            conn.close()
            return


def subprocess_probe(env_id: str, n_envs: int, n_steps: int, repeats: int, env_kwargs: dict) -> tuple[float, float]:
    """Steps/s of ``n_envs`` envs stepped in-process vs. over 2 worker processes, best of ``repeats``."""
    import gymnasium as gym

    actions = np.random.default_rng(0).uniform(-1, 1, (n_steps, n_envs, 4)).astype(np.float32)
    envs = [gym.make(env_id, **env_kwargs) for _ in range(n_envs)]
    context = mp.get_context("forkserver")
    half = n_envs // 2
    pipes, workers = [], []
    for _ in range(2):
        parent, child = context.Pipe()
        worker = context.Process(target=_worker, args=(child, env_id, half, env_kwargs), daemon=True)
        worker.start()
        pipes.append(parent)
        workers.append(worker)
    in_process, two_workers = [], []
    for _ in range(repeats):
        for j, env in enumerate(envs):
            env.reset(seed=j)
        start = time.perf_counter()
        for step_actions in actions:
            for env, action in zip(envs, step_actions, strict=True):
                env.step(action)
        in_process.append(n_envs * n_steps / (time.perf_counter() - start))
        for w, pipe in enumerate(pipes):
            pipe.send(("reset", range(w * half, (w + 1) * half)))
        for pipe in pipes:
            pipe.recv()
        start = time.perf_counter()
        for step_actions in actions:
            for w, pipe in enumerate(pipes):
                pipe.send(("step", step_actions[w * half : (w + 1) * half]))
            for pipe in pipes:
                pipe.recv()
        two_workers.append(n_envs * n_steps / (time.perf_counter() - start))
    for pipe, worker in zip(pipes, workers, strict=True):
        pipe.send(("close", None))
        worker.join()
    return max(in_process), max(two_workers)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--iterations", type=int, default=2, help="collect iterations per config (best is kept)")
    parser.add_argument("--n-groups", type=int, default=4)
    parser.add_argument("--group-size", type=int, default=8)
    parser.add_argument("--no-metaworld", action="store_true")
    parser.add_argument("--output", default="group_rollouts.md", help="report file name in benchmarks/")
    args = parser.parse_args()

    configs = [(POINT_REACH, 1, {}), (POINT_REACH, 5, {})]
    if not args.no_metaworld:
        configs += [(METAWORLD_REACH, 1, {"benchmark_seed": 0}), (METAWORLD_REACH, 5, {"benchmark_seed": 0})]
    rows = []
    for env_id, chunk_size, env_kwargs in configs:
        venv = make_group_vec_env(env_id, args.n_groups, args.group_size, chunk_size, env_kwargs=env_kwargs)
        collect, plain, length = time_collect(venv, args.iterations)
        venv.close()
        rows.append(f"| {env_id} | {chunk_size} | {length:.0f} | {collect:.0f} | {plain:.0f} | {collect / plain:.2f} |")
        print(rows[-1], flush=True)
    probe = []
    if not args.no_metaworld:
        load_before = os.getloadavg()[0]
        in_process, two_workers = subprocess_probe(METAWORLD_REACH, 32, 100, 3, {"benchmark_seed": 0})
        probe = [
            f"| in-process, 1 loop | {in_process:.0f} | 1.00 |",
            f"| 2 worker processes (pipes) | {two_workers:.0f} | {two_workers / in_process:.2f} |",
            "",
            f"Load average (1 min) before the probe: {load_before:.2f} on {os.cpu_count()} cores.",
        ]
        print("\n".join(probe), flush=True)

    body = [
        f"{args.n_groups} groups x {args.group_size} envs, uniform-random numpy policy (no network), "
        f"best of {args.iterations} iterations. `plain loop` steps the same member envs one at a time "
        "(reset with the group seed, step until done), with no batching or recording.",
        "",
        "| env | chunk H | mean episode (env steps) | collect_episodes steps/s | plain loop steps/s | ratio |",
        "| --- | --- | --- | --- | --- | --- |",
        *rows,
    ]
    if probe:
        body += [
            "",
            "## Would 2 worker processes help? (Meta-World reach, 32 envs x 100 steps, best of 3)",
            "",
            "| stepping | steps/s | relative |",
            "| --- | --- | --- |",
            *probe,
        ]
    write_report(args.output, "Group rollouts: env steps/s of GroupRolloutEnv.collect_episodes", "\n".join(body))


if __name__ == "__main__":
    main()
