"""How much GRPO signal an SFT start gives per rollout temperature (issue #16): benchmarks/rollout_temperature.md.

    python benchmarks/bench_rollout_temperature.py [--temperatures 0.25 0.5 1.0] [--starts 10] [--jobs 2]
    python benchmarks/bench_rollout_temperature.py --runs RUN_DIR [RUN_DIR ...] --output NAME.md

GRPO learns only from groups whose rollouts disagree: a group of ``G = 8`` rollouts from one start
that all fail (or all succeed) has ``A_GRPO = 0``. A deterministic BC policy can succeed often
while its sampled rollouts almost never do, so the rollout temperature (the Gaussian std's scale,
``temperature`` of PF-GRPO and GRPO) decides how many groups carry signal. For each mw-ft
candidate (benchmarks/mw-ft/selection.md: BC seed 0 from 10 demos at noise 0.3, its run folder in
the imitation cache; run benchmarks/select_mw_ft.py first) this runs ``--starts`` groups of 8
sampled rollouts from variations the demos did not cover (10, 11, ...) at each temperature, and
reports the success rate of the rollouts and the fraction of groups with mixed outcomes.
``--runs`` measures given run folders instead (any env; starts from reset seed 10 on).
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402
from bench_imitation import Dataset, finished_runs  # noqa: E402
from select_mw_ft import HIGH, LOW, RECORDS  # noqa: E402

GROUP_SIZE = 8
FIRST_START = 10  # the demos (reset seeds 1000..1009) cover variations 0..9


def start_run(task: str, demos: int, noise: float) -> Path:
    """The selection's BC run (seed 0) of ``task``."""
    dataset = Dataset("mw-ft-selection", f"pfrl_gym/MetaWorld-{task}-v3", demos, noise, None)
    finished = finished_runs(dataset, "bc")
    if not finished:
        raise SystemExit(f"no BC run of {task} in the imitation cache: run python benchmarks/select_mw_ft.py first")
    return finished[0]


def group_outcomes(run_dir: str, temperature: float, starts: int) -> list[list[bool]]:
    """Success of ``GROUP_SIZE`` sampled rollouts from each of ``starts`` starts at ``temperature``."""
    import torch as th

    from pfrl_gym.wrappers.success import read_success
    from pfrl_gym.zoo.enjoy import load_run_model
    from pfrl_gym.zoo.runs import Run

    th.set_num_threads(1)
    model, setup = load_run_model(Run.load(run_dir))
    env = setup.make()
    low, high = env.action_space.low, env.action_space.high
    groups = []
    for start in range(FIRST_START, FIRST_START + starts):
        th.manual_seed(start)
        outcomes = []
        for _ in range(GROUP_SIZE):
            observation, _ = env.reset(seed=start)
            success, done = False, False
            while not done:
                with th.no_grad():
                    obs_tensor = model.policy.obs_to_tensor(observation)[0]
                    action = model.policy.forward(obs_tensor, temperature=temperature)[0][0].cpu().numpy()
                observation, _, terminated, truncated, info = env.step(np.clip(action, low, high))
                success = success or read_success(info)
                done = terminated or truncated
            outcomes.append(success)
        groups.append(outcomes)
    env.close()
    return groups


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--temperatures", nargs="+", type=float, default=[0.25, 0.5, 1.0])
    parser.add_argument("--starts", type=int, default=10)
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--noise", type=float, default=0.3)
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--runs", nargs="+", default=None, help="run folders to measure instead of mw-ft's")
    parser.add_argument("--output", default="rollout_temperature.md", help="report file under benchmarks/")
    args = parser.parse_args()
    if args.runs:
        starts = {Path(run).name: (Path(run), "—") for run in args.runs}
    else:
        records = [json.loads(p.read_text()) for p in sorted(RECORDS.glob(f"*_{args.demos}x{args.noise}.json"))]
        starts = {
            r["task"]: (start_run(r["task"], args.demos, args.noise), f"{r['deterministic']:.2f}")
            for r in records
            if LOW <= r["deterministic"] <= HIGH
        }
    jobs = [(name, t) for name in starts for t in args.temperatures]
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(args.jobs, mp_context=context) as pool:
        futures = [pool.submit(group_outcomes, str(starts[name][0]), t, args.starts) for name, t in jobs]
        outcomes = [np.asarray(f.result(), dtype=bool) for f in futures]
    header = " | ".join(f"T = {t:g}: success / mixed groups" for t in args.temperatures)
    lines = [f"| start | deterministic (50 variations) | {header} |", "|---|---|" + "---|" * len(args.temperatures)]
    table: dict[str, list[str]] = {}
    totals: dict[float, list[np.ndarray]] = {t: [] for t in args.temperatures}
    for (name, temperature), groups in zip(jobs, outcomes, strict=True):
        mixed = groups.any(axis=1) & ~groups.all(axis=1)
        totals[temperature].append(groups)
        table.setdefault(name, [starts[name][1]]).append(f"{groups.mean():.2f} / {mixed.mean():.2f}")
    lines += [f"| {task} | " + " | ".join(cells) + " |" for task, cells in table.items()]
    summary = []
    for groups in totals.values():
        stacked = np.concatenate(groups)
        mixed = stacked.any(axis=1) & ~stacked.all(axis=1)
        summary.append(f"{stacked.mean():.2f} / {mixed.mean():.2f}")
    lines.append("| **all** | | " + " | ".join(summary) + " |")
    body = __doc__.split("\n\n", 2)[2].strip()
    body += f"\n\n{args.starts} starts x {GROUP_SIZE} rollouts per task and temperature:\n\n" + "\n".join(lines)
    write_report(args.output, "Rollout temperature: how many GRPO groups carry signal", body)


if __name__ == "__main__":
    main()
