"""Group rollouts (PF-GRPO's rollout phase): env steps/s of ``GroupRolloutEnv.collect_episodes``.

A uniform-random policy (numpy, no network) isolates the rollout machinery. Each row
compares ``collect_episodes`` with a plain loop over the *same* member envs (reset
with the group seed, step one env at a time until its episode ends), so that ratio
is the cost of batching, masking and recording. The two runs are interleaved, so
a change in the machine's load hits them alike. Writes
``benchmarks/group_rollouts.md``::

    python benchmarks/bench_groups.py
    python benchmarks/bench_groups.py --iterations 1 --no-metaworld --output /tmp/group_rollouts.md
"""

from __future__ import annotations

import argparse
import cProfile
import pstats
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


def machinery_share(venv: GroupRolloutEnv, iteration: int) -> float:
    """Fraction of one profiled ``collect_episodes`` spent in the group machinery itself.

    Self time of ``pfrl_gym/algos/groups.py`` plus the observation flattening, over the
    whole call. cProfile inflates Python-level costs more than C-level env physics,
    so this over-estimates the share, but unlike wall-clock ratios it does not move
    with the machine's load.
    """
    profile = cProfile.Profile()
    profile.enable()
    venv.collect_episodes(random_policy(venv.action_dim, seed=iteration), iteration)
    profile.disable()
    timings = pstats.Stats(profile).stats  # (file, line, name) -> (calls, prim calls, tottime, cumtime, callers)
    total = sum(cumtime for (_, _, name), (*_, cumtime, _) in timings.items() if name == "collect_episodes")
    own = sum(t[2] for (file, _, _), t in timings.items() if file.endswith("pfrl_gym/algos/groups.py"))
    own += sum(t[3] for (file, _, name), t in timings.items() if name == "flatten_observations" and "wrappers" in file)
    return own / total


def benchmark_config(env_id: str, chunk_size: int, env_kwargs: dict, args: argparse.Namespace) -> str:
    """One table row: plain loop and ``collect_episodes``, best of ``args.iterations``."""
    shape = (env_id, args.n_groups, args.group_size, chunk_size)
    local = make_group_vec_env(*shape, env_kwargs=env_kwargs)
    rng = np.random.default_rng(0)
    plain, collect, lengths = [], [], []
    for iteration in range(args.iterations):
        plain.append(plain_loop_rate(local, iteration, rng))
        rate, length = collect_rate(local, iteration)
        collect.append(rate)
        lengths.append(length)
    share = machinery_share(local, args.iterations)
    local.close()
    return (
        f"| {env_id} | {chunk_size} | {np.mean(lengths):.0f} | {max(plain):.0f} | {max(collect):.0f} "
        f"| {max(collect) / max(plain):.2f} | {100 * share:.1f}% |"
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
        f"{args.iterations} iterations, the two runs interleaved. `plain loop` steps the same member envs one "
        "at a time (reset with the group seed, step until done), with no batching or recording. On a machine "
        "shared with other jobs, differences under about 20% between the two columns are load noise; "
        "`machinery share` (self time of groups.py plus observation flattening in one profiled "
        "collect_episodes, an over-estimate) is the load-independent measure of the overhead. Where "
        "Meta-World's ratio stays below 1 with a small share, the gap is the stepping order: a batched "
        "rollout steps all 32 MuJoCo envs once per decision (round-robin), the plain loop runs one env "
        "through its whole episode and keeps its model in cache (round-robin alone measured 0.6-0.9x of "
        "sequential on this machine; chunks of H steps per env recover part of it).",
        "",
        "| env | chunk H | mean episode (env steps) | plain loop steps/s | collect_episodes steps/s | ratio "
        "| machinery share |",
        "| --- | --- | --- | --- | --- | --- | --- |",
        *rows,
    ]
    write_report(args.output, "Group rollouts: env steps/s of GroupRolloutEnv.collect_episodes", "\n".join(body))


if __name__ == "__main__":
    main()
