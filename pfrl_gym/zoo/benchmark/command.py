"""The ``pfrl-zoo benchmark`` subcommand: its flags and handler (``pfrl_gym.zoo.cli`` adds it to the parser).

::

    pfrl-zoo benchmark --suite smoke
    pfrl-zoo benchmark --suite mw-dev --seeds 3 --jobs 2
    pfrl-zoo benchmark --suite my_tasks.yml --budget 20000 --out results/mine
    pfrl-zoo benchmark --suite mw-dev --arms bc pf_awr --report benchmarks/offline.md   # a view, runs reused
    pfrl-zoo benchmark --suite mw-ft --arms bc_grpo --seeds 3   # more runs; results.md still covers every arm
    pfrl-zoo benchmark --suite mw-dev --ray --ray-address auto
    pfrl-zoo benchmark --suite mw-ft --arms bc bc_grpo --adopt-from my_pilot.yml benchmarks/my-pilot
"""

from __future__ import annotations

import argparse
import shlex
import sys
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:
    from pfrl_gym.zoo.benchmark.suite import Suite

__all__ = ["add_benchmark_parser"]


def add_benchmark_parser(subparsers: argparse._SubParsersAction) -> None:
    parser = subparsers.add_parser(
        "benchmark",
        help="every arm of the PF-RL protocol on every task and seed of a suite, with a report",
        description="Run (or resume) a benchmark suite of zoo_configs/benchmarks.yml or a YAML file; "
        "writes benchmarks/<suite>/results.md, results.csv and PNG curves.",
    )
    parser.add_argument("--suite", default=None, help="a suite name (smoke, mw-dev, aloha, ...) or a YAML path")
    parser.add_argument("--seeds", type=int, default=None, help="run seeds 0..K-1 (default: the suite's)")
    parser.add_argument("--budget", type=int, default=None, help="env steps of the online arms (default: suite's)")
    parser.add_argument("--arms", nargs="+", default=None, help="only these arms (and the arms they start from)")
    parser.add_argument("--tasks", nargs="+", default=None, help="only these env ids (default: the suite's)")
    parser.add_argument(
        "--ablations", action="store_true", help="progress_heads also trains the paper's loss ablations (w/o td, ...)"
    )
    parser.add_argument("--jobs", type=int, default=1, help="runs in parallel (local processes)")
    parser.add_argument(
        "--report-only",
        action="store_true",
        help="run nothing: write the report from the runs already finished (the others listed as not run yet)",
    )
    parser.add_argument("--out", default=None, help="output folder (default: benchmarks/<suite>)")
    parser.add_argument(
        "--report",
        default=None,
        help="markdown report path; CSV and PNGs beside it. Default <out>/results.md, which covers the whole "
        "suite (its finished runs in <out>) even when --arms/--seeds/--tasks run part of it; a path given here "
        "reports only that part",
    )
    parser.add_argument("--num-threads", type=int, default=1, help="torch threads per run")
    parser.add_argument("--ray", action="store_true", help="dispatch runs as Ray tasks (pip install 'pfrl-gym[ray]')")
    parser.add_argument("--ray-address", default=None, help="Ray cluster address (e.g. auto); needs --ray")
    parser.add_argument(
        "--adopt-from",
        nargs=2,
        metavar=("SUITE", "DIR"),
        default=None,
        help="run nothing: copy the finished runs of SUITE in DIR that are the same runs as this suite's "
        "(equal run fingerprints, parents included), then write the report",
    )
    parser.add_argument(
        "--replace", action="store_true", help="with --adopt-from: also replace records this suite already has"
    )
    parser.add_argument("--list", action="store_true", help="list the suites of zoo_configs/benchmarks.yml and exit")
    parser.set_defaults(handler=_benchmark)


def _benchmark(args: argparse.Namespace, parser: argparse.ArgumentParser) -> int:
    from dataclasses import replace

    from pfrl_gym.zoo.benchmark.runner import run_suite
    from pfrl_gym.zoo.benchmark.suite import list_suites, load_suite
    from pfrl_gym.zoo.executors import make_executor, workers_per_run

    if args.list:
        print("\n".join(list_suites()))
        return 0
    if args.suite is None:
        parser.error("benchmark needs --suite NAME (see --list) or --suite PATH.yml")
    whole = load_suite(args.suite).with_overrides(budget=args.budget)
    suite = whole.with_overrides(seeds=args.seeds)
    if args.seeds is not None:  # the report keeps the suite's other seeds' finished runs
        whole = whole.with_seeds_of(suite)
    if args.arms:
        suite = replace(suite, arms=tuple(args.arms))
    if args.tasks:
        suite = replace(suite, tasks=tuple(args.tasks))
    if args.ablations:
        suite, whole = replace(suite, ablations=True), replace(whole, ablations=True)
    shown = whole if args.report is None else suite  # results.md covers the whole suite; --report, this part
    out = Path(args.out) if args.out else Path("benchmarks") / suite.name
    command = "pfrl-zoo " + " ".join(shlex.quote(a) for a in sys.argv[1:])
    if args.replace and args.adopt_from is None:
        parser.error("--replace only applies to --adopt-from")
    if args.adopt_from is not None:
        _adopt(suite, out, load_suite(args.adopt_from[0]), Path(args.adopt_from[1]), args.replace)
    if args.report_only or args.adopt_from is not None:
        from pfrl_gym.zoo.benchmark.runner import report_finished

        print(f"report: {report_finished(shown, out, command, report=args.report)}")
        return 0
    executor = make_executor(args.jobs, ray=args.ray, ray_address=args.ray_address)
    try:
        outcome = run_suite(
            suite,
            out,
            executor,
            command,
            threads=args.num_threads,
            report=args.report,
            workers=workers_per_run(args.jobs, args.ray),
            report_suite=shown,
        )
    finally:
        executor.shutdown()
    return 0 if outcome.ok else 1


def _adopt(suite: Suite, out: Path, source: Suite, source_dir: Path, replace: bool) -> None:
    """``--adopt-from``: copy the source's matching runs into ``out`` and say what was and was not taken."""
    from pfrl_gym.zoo.benchmark.runner import adopt_runs

    if not source_dir.is_dir():
        raise SystemExit(f"--adopt-from: {source_dir} is not a folder of benchmark runs")
    outcome = adopt_runs(suite, out, source, source_dir, replace=replace)
    for key in outcome.adopted:
        print(f"adopted {key} from {source_dir}")
    for key, reason in outcome.skipped.items():
        print(f"not adopted {key}: {reason}")
    for key in outcome.orphaned:
        print(f"warning: {key} started from a parent record that was just replaced; rerun or adopt it too")
    print(f"{len(outcome.adopted)} runs adopted from {source.name} ({source_dir})")
