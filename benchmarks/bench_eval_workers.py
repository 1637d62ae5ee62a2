"""Evaluation on the rollout workers (issue #17): wall time of one Meta-World evaluation, in one env vs on workers.

    python benchmarks/bench_eval_workers.py [--workers 2] [--repeats 3] [--env pfrl_gym/MetaWorld-coffee-pull-v3]

The evaluation a PF-GRPO / GRPO run makes at every curve point: each of the task's 50 variations once,
deterministic. One column is :func:`pfrl_gym.zoo.evaluation.evaluate` (one env, one forward per env
and decision step, what runs without workers); the other :func:`evaluate_on_group_env` on the group
env of a PF-GRPO run with ``n_workers`` workers (4 groups x 8 envs, the zoo's Meta-World shape: 50
seeds are a batch of 32 and one of 18). The policy is an untrained ``ChunkedPolicy`` shaped as the zoo's
BC starts (MLP 512x512), so every episode runs its full 500 steps: the cost per env step is what a
trained policy's is, but a competent one ends its successes early. Both evaluations run the same
seeds; the table also says whether their successes and lengths agree. Repeats are interleaved (the
2-vCPU VM drifts); the median and range are reported. Writes ``benchmarks/eval_workers.md``.
"""

from __future__ import annotations

import argparse
import statistics
import sys
import time
from pathlib import Path

import numpy as np
import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402

import pfrl_gym  # noqa: E402, F401  (registers the envs)
from pfrl_gym.algos.pf_grpo import PFGRPO  # noqa: E402
from pfrl_gym.zoo.envs import EnvSetup, evaluation_seeds  # noqa: E402
from pfrl_gym.zoo.evaluation import evaluate, evaluate_on_group_env  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--env", default="pfrl_gym/MetaWorld-coffee-pull-v3")
    parser.add_argument("--workers", type=int, default=2)
    parser.add_argument("--repeats", type=int, default=3)
    args = parser.parse_args()
    th.set_num_threads(1)
    model = PFGRPO(
        "ChunkedPolicy", args.env, n_groups=4, group_size=8, chunk_size=5, seed=0, n_workers=args.workers,
        policy_kwargs={"trunk": "mlp", "mlp_hidden": [512, 512]},
    )  # fmt: skip
    env = EnvSetup(args.env, chunk_size=5).make()
    seeds = evaluation_seeds(env, None)
    single, batched, agree = [], [], []
    try:
        for _ in range(args.repeats):
            start = time.perf_counter()
            one = evaluate(model, env, seeds)
            single.append(time.perf_counter() - start)
            start = time.perf_counter()
            many = evaluate_on_group_env(model, model.group_env, seeds)
            batched.append(time.perf_counter() - start)
            same = np.array_equal(one.successes, many.successes) and np.array_equal(one.lengths, many.lengths)
            agree.append(bool(same))
    finally:
        model.group_env.close()
        env.close()
    steps = int(np.sum(one.lengths))

    def cell(times: list[float]) -> str:
        return f"{statistics.median(times):.1f} s ({min(times):.1f}-{max(times):.1f})"

    ratios = [a / b for a, b in zip(single, batched, strict=True)]
    flags = f"--workers {args.workers} --repeats {args.repeats} --env {args.env}"
    command = f"python benchmarks/bench_eval_workers.py {flags}"
    single_rate, batched_rate = steps / statistics.median(single), steps / statistics.median(batched)
    body = f"""Command: `{command}`

One evaluation: {len(seeds)} episodes, {steps} env steps, deterministic actions.

| evaluation | wall time, median (range) | env steps/s |
|---|---:|---:|
| one env (`evaluate`) | {cell(single)} | {single_rate:.0f} |
| {args.workers} rollout workers (`evaluate_on_group_env`) | {cell(batched)} | {batched_rate:.0f} |

Speed-up per repeat: {", ".join(f"{r:.2f}x" for r in ratios)} (median {statistics.median(ratios):.2f}x).
Successes and episode lengths equal in both: {"yes" if all(agree) else "NO"} in {sum(agree)} of {len(agree)} repeats.
"""
    write_report("eval_workers.md", "Evaluation on the rollout workers (issue #17)", body)


if __name__ == "__main__":
    main()
