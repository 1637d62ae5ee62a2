"""Rollout throughput with worker processes (issue #17): env steps/s of a PF-GRPO iteration's rollouts.

    python benchmarks/bench_rollout_throughput.py [--workers 1 2] [--iterations 2] [--repeats 3] [--trunk mlp]

For Meta-World (coffee-pull) and ALOHA (transfer-cube), 4 groups x 8 envs at chunk size 5 as in
PF-GRPO, the policy a ``ChunkedPolicy`` shaped as the zoo's BC starts (MLP trunk 512x512; untrained,
sampled: the forward costs what a trained one costs; ``--trunk transformer`` for the class default).
Rows: the raw env stepped alone on one core (one env, random actions, no wrappers of ours) and
``collect_episodes`` at each worker count (policy forward in this process, env steps in the
workers). ``ratio to ideal`` is rollout steps/s over (raw steps/s x processes that step envs).
Measure on a quiet machine: other jobs on the cores move every column. The rates of a 2-vCPU VM
drift by +-15% from minute to minute, so every row is measured ``--repeats`` times, interleaved
(raw, then each worker count, then again), and reported as the median with the range.
Writes ``benchmarks/rollout_throughput.md``.
"""

from __future__ import annotations

import argparse
import multiprocessing
import os
import statistics
import sys
import time
from pathlib import Path

import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent))
import gymnasium as gym  # noqa: E402
from _report import write_report  # noqa: E402
from bench_wrapper_overhead import single_env_rate  # noqa: E402

import pfrl_gym  # noqa: E402, F401  (registers the envs)
from pfrl_gym.algos.groups import make_group_vec_env  # noqa: E402
from pfrl_gym.algos.policies import ChunkedPolicy  # noqa: E402

ENVS = {
    "Meta-World coffee-pull": "pfrl_gym/MetaWorld-coffee-pull-v3",
    "ALOHA transfer-cube": "pfrl_gym/AlohaTransferCube-v0",
}
CHUNK = 5


def raw_rate(env_id: str, steps: int = 3000) -> float:
    """Env steps/s of one env with random actions, resetting when an episode ends."""
    env = gym.make(env_id)
    rate = single_env_rate(env, steps)
    env.close()
    return rate


def parallel_raw_rate(env_id: str, n_processes: int, steps: int = 3000) -> float:
    """Summed env steps/s of ``n_processes`` processes stepping one raw env each, all at once.

    The machine's own scaling: what ``n_processes`` cores give independent physics with no
    transport at all (shared caches, memory bandwidth and virtual CPUs that are hyperthreads all
    show here). The processes are not pinned, so the scheduler's placement shows too; the
    pinned rollout workers can beat it.
    """
    context = multiprocessing.get_context("spawn")
    with context.Pool(n_processes) as pool:
        pool.map(raw_rate, [env_id] * n_processes, chunksize=1)  # warm-up: imports and first builds
        return float(sum(pool.starmap(raw_rate, [(env_id, steps)] * n_processes, chunksize=1)))


#: policy_kwargs of the zoo's BC / PF-AWR starts on Meta-World and ALOHA (zoo_configs/bc.yml)
TRUNKS = {"mlp": {"trunk": "mlp", "mlp_hidden": [512, 512]}, "transformer": {"trunk": "transformer"}}


def rollout_rate(env_id: str, n_workers: int, iterations: int, trunk: str = "mlp") -> tuple[float, float]:
    """Best env steps/s over ``iterations`` ``collect_episodes`` calls, and the seconds to start the workers."""
    started = time.perf_counter()
    group_env = make_group_vec_env(env_id, 4, 8, chunk_size=CHUNK, seed=0, n_workers=n_workers)
    startup = time.perf_counter() - started
    policy = ChunkedPolicy(group_env.observation_space, group_env.action_space, lambda _: 1e-4, **TRUNKS[trunk])
    policy.set_training_mode(False)

    @th.no_grad()
    def act(observations):
        actions, log_probs, features = policy.forward(observations)
        return actions.numpy(), log_probs.numpy(), features.numpy()

    rates = []
    try:
        for iteration in range(iterations):
            start = time.perf_counter()
            _, stats = group_env.collect_episodes(act, iteration)
            rates.append(stats.total_env_steps / (time.perf_counter() - start))
    finally:
        group_env.close()
    return max(rates), startup


def _paired_ratio(rates: list[float], baseline: list[float]) -> str:
    """Median (min-max) of ``rates[i] / baseline[i]``: each ratio from one pass, minutes apart at most.

    A pass measures every row within a few minutes; the machine's speed drifts more between
    passes than within one, so the per-pass ratio is steadier than a ratio of medians.
    """
    ratios = [a / b for a, b in zip(rates, baseline, strict=True)]
    return f"{statistics.median(ratios):.2f} ({min(ratios):.2f}-{max(ratios):.2f})"


def _spread(values: list[float]) -> str:
    """``median (min-max)`` of a row's repeats."""
    return f"{statistics.median(values):.0f} ({min(values):.0f}-{max(values):.0f})"


def measure(env_id: str, workers: list[int], iterations: int, repeats: int, trunk: str) -> dict[str, list[float]]:
    """Every row's rates, ``repeats`` interleaved passes (so a slow minute of the VM hits every row alike)."""
    rates: dict[str, list[float]] = {}
    for _ in range(repeats):
        rates.setdefault("raw", []).append(raw_rate(env_id))
        for n_processes in [n for n in workers if n > 1]:
            rates.setdefault(f"together-{n_processes}", []).append(parallel_raw_rate(env_id, n_processes))
        for n_workers in workers:
            rate, startup = rollout_rate(env_id, n_workers, iterations, trunk)
            rates.setdefault(f"workers-{n_workers}", []).append(rate)
            rates.setdefault(f"startup-{n_workers}", []).append(startup)
    return rates


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--workers", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--trunk", choices=sorted(TRUNKS), default="mlp")
    parser.add_argument("--output", default="rollout_throughput.md")
    args = parser.parse_args()
    th.set_num_threads(1)
    rows = [
        "| env | rollout | processes stepping envs | env steps/s, median (range) | vs 1 worker, per pass | "
        "ratio to ideal | "
        "worker start (s) |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    for name, env_id in ENVS.items():
        rates = measure(env_id, args.workers, args.iterations, args.repeats, args.trunk)
        raw = statistics.median(rates["raw"])
        rows.append(f"| {name} | raw env, one core | 1 | {_spread(rates['raw'])} | | 1.00 | |")
        for n_processes in [n for n in args.workers if n > 1]:
            together = rates[f"together-{n_processes}"]
            rows.append(
                f"| {name} | raw env, {n_processes} processes at once (unpinned, no transport) | {n_processes} | "
                f"{_spread(together)} | | {statistics.median(together) / (raw * n_processes):.2f} | |"
            )
        first = rates[f"workers-{args.workers[0]}"]
        for n_workers in args.workers:
            rate = statistics.median(rates[f"workers-{n_workers}"])
            startup = statistics.median(rates[f"startup-{n_workers}"])
            label = "in-process" if n_workers == 1 else f"{n_workers} workers"
            rows.append(
                f"| {name} | collect_episodes, {label} | {n_workers} | {_spread(rates[f'workers-{n_workers}'])} | "
                f"{_paired_ratio(rates[f'workers-{n_workers}'], first)} | {rate / (raw * n_workers):.2f} | "
                f"{startup if n_workers > 1 else 0:.1f} |"
            )
    body = f"""
`python benchmarks/bench_rollout_throughput.py {" ".join(sys.argv[1:])}` on {os.cpu_count()} CPUs.

4 groups x 8 envs, chunk size {CHUNK}, a `ChunkedPolicy` with the {args.trunk} trunk ({TRUNKS[args.trunk]})
sampling in this process (one batched forward per decision step), best of {args.iterations} iterations per
measurement, {args.repeats} interleaved measurements per row (median and range). `ratio to ideal` is the
median rollout rate over the median raw single-core rate times the processes stepping envs (issue #17's
goal: >= 0.7; and 2 workers >= 1.7x one). `vs 1 worker, per pass` is the median (range) of each pass's
ratio of the two rollout rates, measured a minute apart. The learner's forward shares the cores with the workers.
The `processes at once` rows run that many raw envs in separate, unpinned processes with no
transport: the machine's scaling for independent physics (the pinned workers can beat it).

{chr(10).join(rows)}
"""
    write_report(args.output, "Rollout throughput: group rollouts in worker processes", body)


if __name__ == "__main__":
    main()
