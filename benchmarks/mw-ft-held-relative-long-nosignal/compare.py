"""GRPO before / after the no-signal fix, and PF-GRPO's lead over the fixed GRPO, per task and seed.

Reads the result.json files of this folder (BC, BC -> GRPO) and of ``../mw-ft-held-relative-long/runs``
(GRPO before the fix, BC -> PF-GRPO), and each new GRPO run's ``train/no_signal`` scalar from its
tensorboard log where the run folder still has one. Run from the repository root:
``python benchmarks/mw-ft-held-relative-long-nosignal/compare.py``.
"""

import glob
import json
import statistics
from pathlib import Path

from tensorboard.backend.event_processing.event_accumulator import EventAccumulator

NEW = Path("benchmarks/mw-ft-held-relative-long-nosignal/runs")
BASE = Path("benchmarks/mw-ft-held-relative-long/runs")
SEEDS = range(3)
#: column -> (runs folder, arm)
COLUMNS = {
    "bc": (NEW, "bc"),
    "grpo_before": (BASE, "bc_grpo"),
    "grpo": (NEW, "bc_grpo"),
    "pf_grpo": (BASE, "bc_pf_grpo"),
}


def success(root: Path, task: str, arm: str, seed: int) -> float | None:
    path = root / task / arm / f"seed{seed}" / "result.json"
    return json.loads(path.read_text())["success"] if path.exists() else None


def no_signal_iterations(task: str, seed: int) -> str:
    events = glob.glob(
        str(NEW / task / "bc_grpo" / f"seed{seed}" / "logs" / "**" / "events.out.tfevents*"), recursive=True
    )
    if not events:
        return "no log"
    log = EventAccumulator(events[0], size_guidance={"scalars": 0})
    log.Reload()
    tags = log.Tags()["scalars"]
    flagged = sum(e.value for e in log.Scalars("train/no_signal")) if "train/no_signal" in tags else 0
    return f"{int(flagged)} of {len(log.Scalars('rollout/success_rate'))}"


def main() -> None:
    tasks = sorted(p.name for p in NEW.iterdir())
    table = {}
    for task in tasks:
        table[task] = {key: [success(root, task, arm, s) for s in SEEDS] for key, (root, arm) in COLUMNS.items()}
        for seed in SEEDS:
            row = table[task]
            print(
                f"{task} seed {seed}: no-signal iterations {no_signal_iterations(task, seed)}, GRPO "
                f"{row['grpo_before'][seed]} -> {row['grpo'][seed]}, PF-GRPO {row['pf_grpo'][seed]}"
            )
    complete = all(None not in row["grpo"] for row in table.values())
    for seed in SEEDS:
        if any(row["grpo"][seed] is None for row in table.values()):
            continue
        means = {
            arm: statistics.mean(row[arm][seed] for row in table.values()) for arm in ("grpo_before", "grpo", "pf_grpo")
        }
        lead = means["pf_grpo"] - means["grpo"]
        print(
            f"seed {seed}: GRPO {means['grpo_before']:.4f} -> {means['grpo']:.4f}, "
            f"PF-GRPO {means['pf_grpo']:.4f}, lead {lead:+.4f}"
        )
    if complete:
        for task, row in table.items():
            difference = statistics.mean(row["pf_grpo"]) - statistics.mean(row["grpo"])
            spread = (statistics.pstdev(row["pf_grpo"]) ** 2 + statistics.pstdev(row["grpo"]) ** 2) ** 0.5
            print(f"{task}: PF-GRPO - GRPO {difference:+.3f}, combined std {spread:.3f}")
        grpo = statistics.mean(statistics.mean(row["grpo"]) for row in table.values())
        pf_grpo = statistics.mean(statistics.mean(row["pf_grpo"]) for row in table.values())
        print(f"all seeds: GRPO {grpo:.4f}, PF-GRPO {pf_grpo:.4f}, lead {pf_grpo - grpo:+.4f}")


if __name__ == "__main__":
    main()
