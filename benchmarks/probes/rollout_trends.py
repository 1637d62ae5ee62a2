"""Probe (issue #16): what the sampled rollouts of a suite's online runs did over training.

    python benchmarks/probes/rollout_trends.py benchmarks/mw-ft-competent [--arms bc_grpo bc_pf_grpo]

A suite report gives each online run's deterministic success curve and run means of its
diagnostics. This reads every run's ``progress.csv`` (one row per iteration) and compares the
first and the last quarter of its iterations: the sampled rollouts' success rate, their mean
episode length (env steps; a Meta-World episode ends at its first success, so a faster policy has
shorter episodes), the fraction of groups whose 8 rollouts all succeeded or all failed (where
A_GRPO is 0 and only A_prog moves the policy), and the fraction that all failed; and, from the
run's ``evaluations.npz``, the mean length of the successful deterministic evaluation episodes at
the run's first evaluation (after 1/curve_points of its budget; the BC start's lengths are not
recorded) and its last (how fast the policy solves what it solves). Writes
``<suite out>/rollout_trends.md``; reads nothing but the runs' files.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _report import BENCHMARK_DIR, write_report  # noqa: E402

from pfrl_gym.zoo.evaluation import load_evaluations  # noqa: E402
from pfrl_gym.zoo.plot import curve  # noqa: E402

COLUMNS = {
    "rollout/success_rate": "sampled success",
    "rollout/mean_episode_length": "episode length",
    "rollout/uniform_groups": "uniform groups",
    "rollout/all_fail_groups": "all-fail groups",
}


def successful_episode_lengths(run_path: Path) -> tuple[float, float]:
    """Mean env steps of the successful evaluation episodes at the first and the last evaluation."""
    history = load_evaluations(run_path)
    lengths = [
        float(np.mean(length[success])) if success.any() else float("nan")
        for length, success in zip(history["ep_lengths"], history["successes"].astype(bool), strict=True)
    ]
    return lengths[0], lengths[-1]


def quarters(values: np.ndarray) -> tuple[float, float]:
    """Means of the first and the last quarter of the iterations."""
    quarter = max(1, len(values) // 4)
    return float(np.nanmean(values[:quarter])), float(np.nanmean(values[-quarter:]))


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("suite_out", type=Path, help="a suite's --out folder (holding runs/)")
    parser.add_argument("--arms", nargs="+", default=["bc_grpo", "bc_pf_grpo"])
    args = parser.parse_args()
    out = args.suite_out.resolve()
    rows: dict[tuple[str, str], list[dict[str, tuple[float, float]]]] = {}
    iterations: dict[tuple[str, str], list[int]] = {}
    for record_path in sorted(out.glob("runs/*/*/seed*/result.json")):
        record = json.loads(record_path.read_text())
        if record["arm"] not in args.arms:
            continue
        run_path = Path(record["run_path"])
        key = (record_path.parents[2].name, record["label"])
        progress = {column: curve(run_path, column)[1] for column in COLUMNS}  # one value per iteration
        trend = {column: quarters(values) for column, values in progress.items()}
        trend["eval length"] = successful_episode_lengths(run_path)
        rows.setdefault(key, []).append(trend)
        iterations.setdefault(key, []).append(len(progress["rollout/success_rate"]))
    names = " | ".join(f"{name}, first → last quarter" for name in COLUMNS.values())
    header = f"| task | arm | seeds | iterations | {names} | successful eval episode length, first → last eval |"
    lines = [header, "|---|---|---:|---:|" + "---:|" * (len(COLUMNS) + 1)]
    for (task, label), trends in rows.items():
        cells = []
        for key in [*COLUMNS, "eval length"]:
            first = np.nanmean([trend[key][0] for trend in trends])
            last = np.nanmean([trend[key][1] for trend in trends])
            digits = 0 if key in ("rollout/mean_episode_length", "eval length") else 2
            cells.append(f"{first:.{digits}f} → {last:.{digits}f}")
        runs = f"{len(trends)} | {np.mean(iterations[task, label]):.0f}"
        lines.append(f"| {task} | {label} | {runs} | " + " | ".join(cells) + " |")
    command = "python benchmarks/probes/rollout_trends.py " + " ".join(
        [str(out.relative_to(BENCHMARK_DIR.parent)), "--arms", *args.arms]
    )
    body = (
        f"`{command}`\n\n{__doc__.split(chr(10) + chr(10), 2)[2].strip()}\n\nMeans over seeds of each run's first and "
        f"last quarter of iterations.\n\n" + "\n".join(lines)
    )
    write_report(str((out / "rollout_trends.md").relative_to(BENCHMARK_DIR)), "Sampled rollouts over training", body)


if __name__ == "__main__":
    main()
