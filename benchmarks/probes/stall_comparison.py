"""mw-ft-stall against mw-ft: the field's stall stop beside GRPO and PF-GRPO from the same BC starts (issue #16).

    python benchmarks/probes/stall_comparison.py [--seeds 0 1]

Reads the finished records of BC -> GRPO (``benchmarks/mw-ft``), BC -> PF-GRPO without the stop
(``benchmarks/mw-ft-targets-none-episode``: mw-ft's PF-GRPO arm before ``stall_patience: 20`` became the zoo
default), GRPO with the stop (``benchmarks/mw-ft-stall``) and PF-GRPO with the stop (``benchmarks/mw-ft``, whose
seeds 0-1 are adopted from ``benchmarks/mw-ft-stall``). All share their BC starts (the same fingerprint, the same
machine type). It writes ``benchmarks/mw-ft-stall/comparison.md``: per task and seed the final deterministic
success on the 50 variations, the env steps of the first evaluation at 0.8 or more, and for the stall arms the
share of rollouts the field stopped and the number of iterations the 320k env steps bought; then the means (a
row needs GRPO and PF-GRPO + stop; an arm's mean is over the rows it has).
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _report import write_report  # noqa: E402

from pfrl_gym.zoo.benchmark.report import steps_to_reach  # noqa: E402
from pfrl_gym.zoo.benchmark.runs import RunKey, read_diagnostics, read_record  # noqa: E402

TASKS = (
    "assembly",
    "basketball",
    "box-close",
    "coffee-pull",
    "hand-insert",
    "lever-pull",
    "peg-insert-side",
    "peg-unplug-side",
)
ARMS = (
    ("mw-ft", "bc_grpo", "GRPO"),
    ("mw-ft-targets-none-episode", "bc_pf_grpo", "PF-GRPO"),
    ("mw-ft-stall", "bc_grpo", "GRPO + field stop"),
    ("mw-ft", "bc_pf_grpo", "PF-GRPO + field stop"),
)
LEVEL = 0.8


BENCHMARKS = Path(__file__).resolve().parents[1]


def record(suite_dir: str, arm: str, task: str, seed: int) -> dict | None:
    return read_record(BENCHMARKS / suite_dir, RunKey(f"pfrl_gym/MetaWorld-{task}-v3", arm, seed))


def cell(run: dict) -> str:
    reached = steps_to_reach(run["curve"], LEVEL)
    text = f"{run['success']:.2f} ({'-' if reached is None else f'{reached / 1000:.0f}k'}"
    logged = read_diagnostics(Path(run["run_path"]), ("rollout/stopped_early", "time/iterations"))
    if "rollout/stopped_early" in logged:
        text += f"; stopped {logged['rollout/stopped_early:mean']:.2f}; {logged['time/iterations']:.0f} it"
    return text + ")"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seeds", type=int, nargs="+", default=[0])
    args = parser.parse_args()
    header = "| task | BC start | " + " | ".join(name for *_, name in ARMS) + " |"
    lines = [header, "|---|---:|" + "---|" * len(ARMS)]
    finals: dict[str, list[float]] = {name: [] for *_, name in ARMS}
    curves: dict[str, list[float]] = {name: [] for *_, name in ARMS}
    ratios: list[float] = []
    for task in TASKS:
        for seed in args.seeds:
            runs = [record(suite, arm, task, seed) for suite, arm, _ in ARMS]
            if runs[0] is None or runs[3] is None:
                continue  # a row needs GRPO and PF-GRPO + stop, so their means are paired
            start = runs[0]["parent_success"]
            cells = ["–" if run is None else cell(run) for run in runs]
            lines.append(f"| {task} (seed {seed}) | {start:.2f} | " + " | ".join(cells) + " |")
            for (_, _, name), run in zip(ARMS, runs, strict=True):
                if run is not None:
                    finals[name].append(run["success"])
                    curves[name].append(float(np.mean(run["curve"]["success"][1:])))
            grpo, stop = steps_to_reach(runs[0]["curve"], LEVEL), steps_to_reach(runs[3]["curve"], LEVEL)
            if grpo is not None and stop is not None:
                ratios.append(stop / grpo)
    means = [f"{np.mean(v):.3f} ({len(v)})" for v in finals.values()]
    lines.append("| mean final (runs) | | " + " | ".join(means) + " |")
    lines.append("| mean of the 6 evaluations | | " + " | ".join(f"{np.mean(v):.3f}" for v in curves.values()) + " |")
    ratio_text = (
        f"Env steps to {LEVEL} of PF-GRPO + field stop over GRPO's, where both got there: "
        + ", ".join(f"{r:.2f}" for r in ratios)
        + (f" (median {np.median(ratios):.2f})" if ratios else "")
    )
    command = "python benchmarks/probes/stall_comparison.py " + " ".join(sys.argv[1:])
    body = (
        f"`{command}`\n\nFinal deterministic success (env steps of the first evaluation at >= {LEVEL}; for the stop "
        "arms the mean share of rollouts the field stopped and the iterations run).\n\n"
        + "\n".join(lines)
        + f"\n\n{ratio_text}\n"
    )
    write_report("mw-ft-stall/comparison.md", "mw-ft with and without the field's stall stop", body)


if __name__ == "__main__":
    main()
