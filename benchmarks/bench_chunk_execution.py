"""How to execute an action chunk (issue #15): open loop, receding horizon or temporal ensembling.

    python benchmarks/bench_chunk_execution.py [--groups mw10 aloha50] [--jobs 2]

Re-evaluates the BC runs that ``benchmarks/bench_imitation.py`` trained (their folders in
benchmarks/.cache/imitation/runs; run that benchmark first) under each execution mode of
:class:`pfrl_gym.wrappers.ActionChunkWrapper`, on the same evaluation starts and deterministically:

- ``open loop``: all ``H = 5`` actions of a chunk, then the next chunk (the default);
- ``execute_steps: k``: the first ``k`` actions, then a new chunk (a receding horizon);
- ``temporal_ensemble: m``: a new chunk every step, the step's action the average of every chunk
  that covers it, weights ``exp(-m * i)`` with ``i = 0`` the oldest (ACT, Zhao et al. 2023).

The model is unchanged: only how its chunks reach the env differs. Writes
benchmarks/chunk_execution.md.
"""

from __future__ import annotations

import argparse
import dataclasses
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402
from bench_imitation import GROUPS, _short, finished_runs  # noqa: E402

#: label -> (execute_steps, temporal_ensemble)
MODES: dict[str, tuple[int | None, float | None]] = {
    "open loop (H = 5)": (None, None),
    "execute_steps: 2": (2, None),
    "execute_steps: 1": (1, None),
    "temporal_ensemble: 0.1": (None, 0.1),
}


def evaluate_run(run_dir: str, mode: str, episodes: int | None) -> float:
    """Deterministic success of one run's final model under one execution mode."""
    import torch as th

    from pfrl_gym.zoo.enjoy import load_run_model
    from pfrl_gym.zoo.envs import evaluation_seeds
    from pfrl_gym.zoo.evaluation import evaluate
    from pfrl_gym.zoo.runs import Run

    th.set_num_threads(1)
    run = Run.load(run_dir)
    execute_steps, temporal_ensemble = MODES[mode]
    config = dataclasses.replace(run.config, execute_steps=execute_steps, temporal_ensemble=temporal_ensemble)
    model, setup = load_run_model(dataclasses.replace(run, config=config))
    env = setup.make()
    result = evaluate(model, env, evaluation_seeds(env, episodes), deterministic=True)
    env.close()
    return float(result.success_rate)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--groups", nargs="+", default=["mw10", "aloha50"], choices=list(GROUPS))
    parser.add_argument("--jobs", type=int, default=2)
    args = parser.parse_args()
    jobs = [
        (dataset, run, mode)
        for group in args.groups
        for dataset in GROUPS[group]
        for run in finished_runs(dataset, "bc")
        for mode in MODES
    ]
    if not jobs:
        raise SystemExit("no BC runs in the cache: run python benchmarks/bench_imitation.py --arms bc first")
    context = multiprocessing.get_context("spawn")
    with ProcessPoolExecutor(args.jobs, mp_context=context) as pool:
        futures = [pool.submit(evaluate_run, str(run), mode, dataset.eval_episodes) for dataset, run, mode in jobs]
        results = [future.result() for future in futures]
    success: dict[tuple[str, str], list[float]] = {}
    for (dataset, _, mode), value in zip(jobs, results, strict=True):
        success.setdefault((dataset.env_id, mode), []).append(value)
    lines = [
        "Deterministic success of the same BC models (one per seed), mean ± std over seeds:",
        "",
        "| task | " + " | ".join(MODES) + " |",
        "|---|" + "---|" * len(MODES),
    ]
    env_ids = list(dict.fromkeys(dataset.env_id for dataset, _, _ in jobs))
    means: dict[str, list[float]] = {mode: [] for mode in MODES}
    for env_id in env_ids:
        cells = []
        for mode in MODES:
            values = success[(env_id, mode)]
            means[mode].append(float(np.mean(values)))
            cells.append(f"{np.mean(values):.2f} ± {np.std(values):.2f} (n={len(values)})")
        lines.append(f"| {_short(env_id)} | " + " | ".join(cells) + " |")
    lines.append("| **mean** | " + " | ".join(f"**{np.mean(means[mode]):.2f}**" for mode in MODES) + " |")
    body = __doc__.split("\n\n", 2)[2].strip() + "\n\n" + "\n".join(lines)
    body += f"\n\nThis run: groups {' '.join(args.groups)}, {args.jobs} evaluations at a time."
    write_report(
        "chunk_execution.md", "Executing action chunks: open loop, receding horizon, temporal ensembling", body
    )


if __name__ == "__main__":
    main()
