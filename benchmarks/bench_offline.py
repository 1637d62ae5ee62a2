"""Offline PF-RL on Meta-World: BC vs PF-AWR from the same noisy demonstrations, equal gradient steps.

    python benchmarks/bench_offline.py [--tasks assembly-v3 shelf-place-v3 pick-place-wall-v3]
        [--seeds 0 1 2] [--demos 10] [--noise 0.3] [--steps 3000] [--chunk-size 5] [--jobs 2]

Per task: ``--demos`` scripted-expert episodes at ``--noise`` (they include failures),
collected once and shared by every arm and seed. Each run trains from scratch for
``--steps`` gradient steps and is evaluated on Meta-World's protocol (each of the 50
task variations once, deterministic actions). Writes benchmarks/offline.md.
"""

from __future__ import annotations

import argparse
import multiprocessing as mp
import time
from pathlib import Path

import numpy as np
from _report import BENCHMARK_DIR, write_report

ARMS = {"bc": None, "pf_awr": 0.5}


def run(job: tuple[str, str, int, argparse.Namespace]) -> dict:
    task, arm, seed, args = job
    import gymnasium as gym
    import torch

    torch.set_num_threads(1)
    import pfrl_gym  # noqa: F401
    from pfrl_gym.algos.pf_awr import PFAWR
    from pfrl_gym.wrappers import ActionChunkWrapper, InstructionWrapper
    from pfrl_gym.zoo.evaluation import evaluate

    env_id = f"pfrl_gym/MetaWorld-{task}"

    def make_env():
        return ActionChunkWrapper(InstructionWrapper(gym.make(env_id)), args.chunk_size)

    start = time.perf_counter()
    model = PFAWR(
        "ChunkedPolicy",
        make_env(),
        str(demo_path(task, args)),
        beta=ARMS[arm],
        batch_size=256,
        learning_rate=3e-4,
        features=args.features,
        policy_kwargs=dict(trunk=args.trunk),
        seed=seed,
        diagnostics_interval=0,
    )
    model.learn(args.steps)
    train_seconds = time.perf_counter() - start
    diagnostics = model.diagnostics()
    result = evaluate(model, make_env(), list(range(50)))
    return dict(
        task=task,
        arm=arm,
        seed=seed,
        success=result.success_rate,
        train_seconds=train_seconds,
        eval_seconds=time.perf_counter() - start - train_seconds,
        voc_success=diagnostics.get("progress/voc_success", float("nan")),
    )


def demo_path(task: str, args: argparse.Namespace) -> Path:
    return BENCHMARK_DIR / ".cache" / f"{task}-n{args.demos}-noise{args.noise}"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--tasks", nargs="+", default=["assembly-v3", "shelf-place-v3", "pick-place-wall-v3"])
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--noise", type=float, default=0.3)
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--chunk-size", type=int, default=5)
    parser.add_argument("--features", default="policy")
    parser.add_argument("--trunk", default="mlp")
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--out", default="offline.md")
    args = parser.parse_args()

    import pfrl_gym  # noqa: F401
    from pfrl_gym.data import collect_demos, dataset_summary

    wall = time.perf_counter()
    demo_rates = {}
    for task in args.tasks:
        path = demo_path(task, args)
        if not path.exists():
            collect_demos(f"pfrl_gym/MetaWorld-{task}", args.demos, noise=args.noise, seed=1000, path=path)
        demo_rates[task] = dataset_summary(path)["success_rate"]
    jobs = [(task, arm, seed, args) for task in args.tasks for seed in args.seeds for arm in ARMS]
    with mp.get_context("spawn").Pool(args.jobs) as pool:
        results = pool.map(run, jobs)
    wall = time.perf_counter() - wall

    rows, run_rows = [], []
    for task in args.tasks:
        cells = []
        for arm in ARMS:
            mine = [r for r in results if r["task"] == task and r["arm"] == arm]
            success = np.array([r["success"] for r in mine])
            minutes = np.mean([r["train_seconds"] for r in mine]) / 60
            cells.append(f"{success.mean():.2f} ± {success.std():.2f} ({minutes:.1f} min)")
        rows.append(f"| {task} | {demo_rates[task]:.1f} | " + " | ".join(cells) + " |")
    for r in results:
        run_rows.append(
            f"| {r['task']} | {r['arm']} | {r['seed']} | {r['success']:.2f} | {r['voc_success']:.2f} | "
            f"{r['train_seconds']:.0f} | {r['eval_seconds']:.0f} |"
        )
    body = f"""
{args.demos} demonstrations per task from the scripted expert at action noise {args.noise}
(demo success rate in the table), chunk size {args.chunk_size}, {args.steps} gradient steps of
batch 256 for both arms (BC is PF-AWR with `beta=None`: same code path, the field trains
too), policy `ChunkedPolicy(trunk="{args.trunk}", action_head="gaussian")`, field features
`{args.features}`, lr 3e-4, seeds {args.seeds}. Success: each of Meta-World's 50 task
variations once, deterministic actions; mean ± std over seeds, and the mean training time.
Total wall time {wall / 60:.1f} min with {args.jobs} parallel jobs on this machine.

| task | demo success | BC | PF-AWR (beta 0.5) |
|---|---:|---:|---:|
{chr(10).join(rows)}

Every run (VOC of the field on the stored successful demonstrations at the end):

| task | arm | seed | success | VOC (successes) | train s | eval s |
|---|---|---:|---:|---:|---:|---:|
{chr(10).join(run_rows)}
"""
    write_report(args.out, "Offline PF-RL on Meta-World: BC vs PF-AWR", body)


if __name__ == "__main__":
    main()
