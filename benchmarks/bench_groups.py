"""Group rollouts (PF-GRPO's rollout phase): env steps/s of ``GroupRolloutEnv.collect_episodes``.

A uniform-random policy (numpy, no network) isolates the rollout machinery. Each row
compares ``collect_episodes`` with a plain loop over the *same* member envs (reset
with the group seed, step one env at a time until its episode ends), so that ratio
is the cost of batching, masking and recording; and ``collect_episodes`` with the
member envs in 2 worker processes (``n_workers=2``) against in-process. The three
runs are interleaved, so a change in the machine's load hits them alike. Writes
``benchmarks/group_rollouts.md``::

    python benchmarks/bench_groups.py
    python benchmarks/bench_groups.py --iterations 1 --no-metaworld --output /tmp/group_rollouts.md
"""

from __future__ import annotations

import argparse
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


def plain_loop_rate(venv: GroupRolloutEnv, iteration: int, rng: np.random.Generator) -> float:
    """Env steps/s of one episode per member env, one env at a time: the floor of the env cost."""
    steps = 0
    start = time.perf_counter()
    for j, env in enumerate(venv.envs):
        env.reset(seed=int(venv.iteration_seeds(iteration)[j // venv.group_size]))
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(rng.uniform(-1.0, 1.0, venv.action_dim).astype(np.float32))
            steps += info.get("chunk_steps", 1)
            done = terminated or truncated
    return steps / (time.perf_counter() - start)


def collect_rate(venv: GroupRolloutEnv, iteration: int) -> tuple[float, float]:
    """Env steps/s of one ``collect_episodes`` call with a random policy, and its mean episode length."""
    start = time.perf_counter()
    _, stats = venv.collect_episodes(random_policy(venv.action_dim, seed=iteration), iteration)
    return stats.total_env_steps / (time.perf_counter() - start), stats.mean_episode_length


def benchmark_config(env_id: str, chunk_size: int, env_kwargs: dict, args: argparse.Namespace) -> str:
    """One table row: plain loop, in-process and 2-worker ``collect_episodes``, best of ``args.iterations``."""
    shape = (env_id, args.n_groups, args.group_size, chunk_size)
    local = make_group_vec_env(*shape, env_kwargs=env_kwargs)
    workers = make_group_vec_env(*shape, env_kwargs=env_kwargs, n_workers=2)
    rng = np.random.default_rng(0)
    plain, in_process, two_workers, lengths = [], [], [], []
    for iteration in range(args.iterations):
        plain.append(plain_loop_rate(local, iteration, rng))
        rate, length = collect_rate(local, iteration)
        in_process.append(rate)
        lengths.append(length)
        two_workers.append(collect_rate(workers, iteration)[0])
    local.close()
    workers.close()
    best_plain, best_local, best_workers = max(plain), max(in_process), max(two_workers)
    return (
        f"| {env_id} | {chunk_size} | {np.mean(lengths):.0f} | {best_plain:.0f} | {best_local:.0f} "
        f"| {best_local / best_plain:.2f} | {best_workers:.0f} | {best_workers / best_local:.2f} |"
    )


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
        rows.append(benchmark_config(env_id, chunk_size, env_kwargs, args))
        print(rows[-1], flush=True)
    body = [
        f"{args.n_groups} groups x {args.group_size} envs, uniform-random numpy policy (no network), best of "
        f"{args.iterations} iterations, the three runs interleaved. `plain loop` steps the same member envs one "
        "at a time (reset with the group seed, step until done), with no batching or recording; `in-process` "
        "and `2 workers` are `collect_episodes` with `n_workers=1` and `n_workers=2`.",
        "",
        "| env | chunk H | mean episode (env steps) | plain loop steps/s | in-process steps/s "
        "| in-process / plain | 2 workers steps/s | 2 workers / in-process |",
        "| --- | --- | --- | --- | --- | --- | --- | --- |",
        *rows,
    ]
    write_report(args.output, "Group rollouts: env steps/s of GroupRolloutEnv.collect_episodes", "\n".join(body))


if __name__ == "__main__":
    main()
