"""Which Meta-World tasks are in the fine-tuning regime (issue #16): writes benchmarks/mw-ft/selection.md.

    python benchmarks/select_mw_ft.py [--jobs 2] [--demos 10] [--noise 0.3] [--hold 100 --relative]

The ``mw-ft`` suite fine-tunes online from an SFT start that is competent but not finished,
as the paper does (SFT VLAs at 79-97%, here 20-80%). This trains the library's BC with its
zoo defaults (zoo_configs/bc.yml, seed 0) on the same demonstrations the suite uses (reset
seeds from 1000, action noise 0.3) on every Meta-World v3 task except the four kept for
independent checks (coffee-push, disassemble, stick-pull, bin-picking), and evaluates it on
the 50 variations, deterministic and sampled. Tasks whose deterministic success lies in
[0.2, 0.8] qualify; the suite takes the ``SUITE_SIZE`` qualifying tasks whose success is closest
to 0.5 (most room both to climb and to fall; ties by name). Records go to
benchmarks/mw-ft/selection/ and are reused. ``--hold N --relative`` measures the library's opt-in
Meta-World imitation data instead (demos recorded N steps past success, relative-position
observations; benchmarks/imitation.md) and reports to benchmarks/mw-ft/selection_hold<N>_rel.md.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import BENCHMARK_DIR, write_report  # noqa: E402
from bench_imitation import Dataset, collect, data_suffix, run_library_arm  # noqa: E402

#: kept out of every suite and config on purpose: they are used for independent checks
HELD_OUT_TASKS = ("coffee-push", "disassemble", "stick-pull", "bin-picking")
RECORDS = BENCHMARK_DIR / "mw-ft" / "selection"
LOW, HIGH = 0.2, 0.8
SUITE_SIZE = 8


def candidate_tasks() -> list[str]:
    import metaworld

    names = sorted(name.removesuffix("-v3") for name in metaworld.MT50().train_classes)
    return [name for name in names if name not in HELD_OUT_TASKS]


def selection_dataset(task: str, demos: int, noise: float, hold: int = 0, relative: bool = False) -> Dataset:
    """The demonstrations a task's selection record is measured on."""
    return Dataset("mw-ft-selection", f"pfrl_gym/MetaWorld-{task}-v3", demos, noise, None, hold, relative)


def record_path(task: str, demos: int, noise: float, hold: int = 0, relative: bool = False) -> Path:
    return RECORDS / f"{task}_{demos}x{noise}{data_suffix(hold, relative)}.json"


def measure(task: str, demos: int, noise: float, hold: int = 0, relative: bool = False) -> Path:
    dataset = selection_dataset(task, demos, noise, hold, relative)
    collect(dataset)
    record = run_library_arm(dataset, "bc", seed=0)
    record.update({"task": task, "dataset": asdict(dataset)})
    path = record_path(task, demos, noise, hold, relative)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1))
    return path


def report(demos: int, noise: float, hold: int = 0, relative: bool = False) -> None:
    rows, chosen, qualifying = [], [], []
    suffix = data_suffix(hold, relative)
    for path in sorted(RECORDS.glob(f"*_{demos}x{noise}{suffix}.json")):
        record = json.loads(path.read_text())
        qualifies = LOW <= record["deterministic"] <= HIGH
        chosen += [record["task"]] if qualifies else []
        qualifying += [(abs(record["deterministic"] - 0.5), record["task"])] if qualifies else []
        rows.append(
            f"| {record['task']} | {record['deterministic']:.2f} | {record['sampled']:.2f} | "
            f"{'yes' if qualifies else ''} |"
        )
    body = __doc__.split("\n\n", 2)[2].strip()
    data = f"; recorded {hold} steps past success" if hold else ""
    data += "; relative-position observations" if relative else ""
    body += f"\n\n{demos} demonstrations per task at noise {noise}{data}; BC seed 0, 50 variations.\n\n"
    body += "| task | BC deterministic | BC sampled | in [0.2, 0.8] |\n|---|---|---|---|\n" + "\n".join(rows)
    body += f"\n\nQualifying ({len(chosen)}): {', '.join(chosen) or 'none'}."
    suite = sorted(task for _, task in sorted(qualifying)[:SUITE_SIZE])
    measured = len(rows)
    body += f"\n\nThe suite's {SUITE_SIZE} (closest to 0.5 of the {measured} tasks measured): {', '.join(suite)}."
    title = "mw-ft: Meta-World tasks whose SFT start is competent but not finished"
    write_report(f"mw-ft/selection{suffix}.md", title + (" (opt-in imitation data)" if suffix else ""), body)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--demos", type=int, default=10)
    parser.add_argument("--noise", type=float, default=0.3)
    parser.add_argument("--tasks", nargs="+", default=None, help="a subset of the candidates")
    parser.add_argument("--hold", type=int, default=0, help="demo steps recorded past each first success")
    parser.add_argument("--relative", action="store_true", help="relative-position observations (env_kwargs)")
    args = parser.parse_args()
    tasks = args.tasks or candidate_tasks()
    if bad := sorted(set(tasks) & set(HELD_OUT_TASKS)):
        raise SystemExit(f"{', '.join(bad)} are kept for independent checks: leave them out")
    data = (args.demos, args.noise, args.hold, args.relative)
    todo = [t for t in tasks if not record_path(t, *data).exists()]
    with ProcessPoolExecutor(args.jobs, mp_context=multiprocessing.get_context("spawn")) as pool:
        futures = {pool.submit(measure, task, *data): task for task in todo}
        for future in as_completed(futures):
            try:
                print("done:", future.result(), flush=True)
            except Exception as error:  # one failed task does not stop the others
                print(f"FAILED {futures[future]}: {error!r}", flush=True)
    report(*data)


if __name__ == "__main__":
    main()
