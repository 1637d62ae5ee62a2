"""``pfrl-zoo benchmark``: every (task, arm, seed) of a suite, parents first, J at a time, resumable.

The driver (this process) collects each task's demonstrations once, then hands runs to a
:class:`~pfrl_gym.zoo.executors.RunExecutor` (local processes or Ray tasks) as soon as the run
they start from has finished, and writes the report when all have ended. A run whose
``result.json`` exists with the suite's current fingerprint is not redone, so an interrupted
suite resumes where it stopped and a changed budget reruns only what it changes. A failed run
is reported (its ``error.txt`` holds the traceback), the runs that start from it are skipped,
and the others still finish; the command then exits non-zero.
"""

from __future__ import annotations

import concurrent.futures
import time
from dataclasses import dataclass, field
from pathlib import Path

from pfrl_gym.zoo.benchmark.report import write_report
from pfrl_gym.zoo.benchmark.runs import (
    RunKey,
    RunRecord,
    demos_dir,
    execute_run,
    read_record,
    run_dir,
    write_record,
)
from pfrl_gym.zoo.benchmark.suite import Suite
from pfrl_gym.zoo.executors import RunExecutor, RunResources, failure_message

__all__ = ["AdoptOutcome", "SuiteOutcome", "adopt_runs", "collect_suite_demos", "report_finished", "run_suite"]


@dataclass
class SuiteOutcome:
    """What a suite run ended with."""

    records: dict[RunKey, RunRecord]
    failed: dict[RunKey, str] = field(default_factory=dict)
    skipped: dict[RunKey, str] = field(default_factory=dict)
    reused: int = 0
    report: Path | None = None

    @property
    def ok(self) -> bool:
        return not self.failed and not self.skipped


def collect_suite_demos(suite: Suite, out_dir: Path, verbose: int = 1) -> None:
    """Each task's ``demos`` scripted-expert episodes at ``demo_noise``, recorded ``demo_steps_after_success``
    steps past their success in envs made with the suite's ``env_kwargs`` (once; reused while all of these match)."""
    from pfrl_gym.data.demos import collect_demos, dataset_summary

    for task in suite.tasks:
        path = demos_dir(out_dir, task)
        if path.exists():
            summary = dataset_summary(path)
            # datasets written before the env keywords were recorded (None) are trusted on the rest
            same_env = summary["env_kwargs"] is None or summary["env_kwargs"] == dict(suite.env_kwargs)
            if same_env and (summary["episodes"], summary["noise"], summary["steps_after_success"]) == (
                suite.demos,
                suite.noise_for(task),
                suite.demo_steps_after_success,
            ):
                continue
        if verbose:
            print(f"collecting {suite.demos} expert demos of {task} (noise {suite.noise_for(task):g})", flush=True)
        collect_demos(
            task,
            suite.demos,
            noise=suite.noise_for(task),
            seed=1000,
            path=path.resolve(),
            env_kwargs=dict(suite.env_kwargs),
            steps_after_success=suite.demo_steps_after_success,
            overwrite=True,
        )


def suite_keys(suite: Suite) -> list[RunKey]:
    """Every (task, arm, seed) of the suite, parents before children."""
    return [RunKey(task, arm, seed) for task in suite.tasks for arm in suite.arms for seed in suite.seeds]


def finished_records(suite: Suite, out: Path) -> dict[RunKey, RunRecord]:
    """The records under ``out`` made with the suite's current fingerprints."""
    fingerprints = {(task, arm): suite.accepted_fingerprints(arm, task) for task in suite.tasks for arm in suite.arms}
    records = {}
    for key in suite_keys(suite):  # the fingerprint does not depend on the seed
        record = read_record(out, key, fingerprints[key.task, key.arm])
        if record is not None:
            records[key] = record
    return records


def _has_model(record: RunRecord) -> bool:
    """Whether the run folder of a record still holds its final model (children start from it)."""
    run_path = record.get("run_path")
    return bool(run_path) and any(Path(run_path).glob("*.zip"))


def report_finished(suite: Suite, out_dir: str | Path, command: str, report: str | Path | None = None) -> Path:
    """Write the suite's report from its finished runs only; the missing ones are listed as not run yet."""
    return _write_suite_report(suite, Path(out_dir).resolve(), SuiteOutcome(records={}), command, time.time(), report)


def _write_suite_report(
    shown: Suite, out: Path, outcome: SuiteOutcome, command: str, started: float, report: str | Path | None
) -> Path:
    """The report of ``shown``: this run's records, failures and skips over the finished runs already in ``out``."""
    keys = suite_keys(shown)
    records = {**finished_records(shown, out), **outcome.records}
    records = {key: records[key] for key in keys if key in records}
    failed = {key: outcome.failed[key] for key in keys if key in outcome.failed}
    skipped = {key: outcome.skipped.get(key, "not run yet") for key in keys if key not in records and key not in failed}
    return write_report(shown, out, records, failed, skipped, command, started, report)


@dataclass
class AdoptOutcome:
    """What :func:`adopt_runs` took over (``adopted``) and why it left the other source records."""

    adopted: list[RunKey] = field(default_factory=list)
    skipped: dict[RunKey, str] = field(default_factory=dict)
    orphaned: list[RunKey] = field(default_factory=list)
    """Finished children in the destination whose parent record was replaced and which were not."""


def adopt_runs(
    suite: Suite, out_dir: str | Path, source: Suite, source_dir: str | Path, replace: bool = False
) -> AdoptOutcome:
    """Copy into ``out_dir`` the finished runs of ``source`` that are runs of ``suite`` as well.

    A record of ``source`` is adopted for a (task, arm, seed) of ``suite`` when it counts in its own
    suite (one of ``source``'s accepted fingerprints) and the two suites' run fingerprints of the arm
    are equal (:meth:`~pfrl_gym.zoo.benchmark.suite.Suite.run_fingerprint`: the same resolved config,
    demonstrations, budgets and parents). A child is adopted only together with its parent, or onto a
    parent record in ``out_dir`` that is the run it started from or a reproduction of it (the same final
    success: a seeded run rerun on the same machine type), so every adopted child keeps its own start.
    Every seed of ``suite`` is looked for in ``source_dir``, also seeds that ``source``'s own list lacks
    (records a ``--seeds K`` run left there). The copy carries ``suite``'s fingerprint and an ``adopted_from``
    entry (source suite, folder and fingerprint); its ``run_path`` still points at the source's model.

    :param replace: also replace a finished record of ``out_dir`` (e.g. one made on another machine,
        whose parent differs from the source's); without it such keys are left as they are.
    """
    out, source_out = Path(out_dir).resolve(), Path(source_dir).resolve()
    if out == source_out:
        raise ValueError(f"adopt_runs: the source folder is the destination ({out})")
    outcome = AdoptOutcome()
    existing = finished_records(suite, out)
    source_records = finished_records(source.with_seeds_of(suite), source_out)
    for key in suite_keys(suite):  # parents before children
        record = source_records.get(key)
        if record is None:
            continue
        if source.run_fingerprint(key.arm, key.task) != suite.run_fingerprint(key.arm, key.task):
            outcome.skipped[key] = f"{source.name}'s {key.arm} is another run (its run fingerprint differs)"
            continue
        if key in existing and existing[key].get("run_path") == record.get("run_path"):
            outcome.skipped[key] = "the same run is already there"
            continue
        if key in existing and not replace:
            outcome.skipped[key] = f"{out} already has a finished record (replace=True to take the source's)"
            continue
        parent = key.parent
        if parent is not None and parent not in outcome.adopted:
            if not _same_run(existing.get(parent), source_records.get(parent)):
                outcome.skipped[key] = f"its parent {parent.arm} in {out} is not the run it started from"
                continue
        adopted = dict(record)
        adopted["fingerprint"] = suite.fingerprint(key.arm, key.task)
        adopted["suite"] = suite.name
        adopted["adopted_from"] = {"suite": source.name, "dir": str(source_out), "fingerprint": record["fingerprint"]}
        folder = run_dir(out, key)
        folder.mkdir(parents=True, exist_ok=True)
        write_record(folder, adopted)
        existing[key] = adopted
        outcome.adopted.append(key)
    replaced = set(outcome.adopted)
    outcome.orphaned = [key for key in existing if key.parent in replaced and key not in replaced]
    return outcome


def _same_run(here: RunRecord | None, there: RunRecord | None) -> bool:
    """Whether two records of one (task, arm, seed) with equal run fingerprints are the same start for a child:
    the very run (same folder), or a reproduction of it (the same final success, overall and per task, as a
    rerun of a seeded run on one machine type gives)."""
    if here is None or there is None:
        return False
    if here.get("run_path") == there.get("run_path"):
        return True
    return here.get("success") == there.get("success") and here.get("task_success") == there.get("task_success")


def run_suite(
    suite: Suite,
    out_dir: str | Path,
    executor: RunExecutor,
    command: str,
    threads: int = 1,
    verbose: int = 1,
    report: str | Path | None = None,
    workers: int = 1,
    report_suite: Suite | None = None,
) -> SuiteOutcome:
    """Run (or resume) ``suite`` into ``out_dir`` through ``executor`` and write its report.

    :param command: the command line, for the report's provenance.
    :param threads: torch threads per run (and the CPUs each run asks a Ray cluster for).
    :param workers: rollout workers of a run whose zoo config says ``n_workers: auto``
        (``pfrl-zoo benchmark`` gives each of its ``--jobs`` runs an equal share of the CPUs).
    :param report: where the markdown report goes (default ``<out_dir>/results.md``; see
        :func:`~pfrl_gym.zoo.benchmark.report.write_report`).
    :param report_suite: the suite the report covers, when ``suite`` runs only part of it (some
        arms, seeds or tasks): its other finished runs in ``out_dir`` are reported beside this
        run's, its unfinished ones listed as not run yet. Default: ``suite`` itself.
    """
    out = Path(out_dir).resolve()  # workers (Ray's included) do not share the driver's working directory
    out.mkdir(parents=True, exist_ok=True)
    started = time.time()
    collect_suite_demos(suite, out, verbose)
    keys = suite_keys(suite)
    outcome = SuiteOutcome(records=finished_records(suite, out))
    for key in keys:  # a child still to run needs its parent's model, not only its record
        parent = key.parent
        if key not in outcome.records and parent in outcome.records and not _has_model(outcome.records[parent]):
            if verbose:
                print(f"{parent} has a record but no model (a fresh checkout?): running it again for {key}", flush=True)
            del outcome.records[parent]
    outcome.reused = len(outcome.records)
    if verbose and outcome.reused:
        print(f"{outcome.reused} of {len(keys)} runs already finished in {out}: kept", flush=True)
    waiting = [key for key in keys if key not in outcome.records]
    resources = RunResources(cpus=float(threads))
    running: dict[concurrent.futures.Future, RunKey] = {}

    def submit_ready() -> None:
        for key in list(waiting):
            parent = key.parent
            if parent in outcome.failed or parent in outcome.skipped:
                waiting.remove(key)
                outcome.skipped[key] = f"its parent {parent.arm} did not finish"
            elif parent is None or parent in outcome.records:
                waiting.remove(key)
                future = executor.submit(execute_run, suite, key, str(out), threads, 0, workers, resources=resources)
                running[future] = key

    submit_ready()
    while running:
        done, _ = concurrent.futures.wait(running, return_when=concurrent.futures.FIRST_COMPLETED)
        for future in done:
            key = running.pop(future)
            try:
                outcome.records[key] = future.result()
            except Exception as error:  # noqa: BLE001  (reported below and in the report, never dropped)
                outcome.failed[key] = failure_message(error)
                if verbose:
                    print(f"FAILED {key}: {outcome.failed[key]} (see {run_dir(out, key) / 'error.txt'})", flush=True)
                continue
            if verbose:
                record = outcome.records[key]
                print(
                    f"done {key}: success {record['success']:.2f} [{record['wall_seconds']:.0f} s] "
                    f"({len(outcome.records)}/{len(keys)})",
                    flush=True,
                )
        submit_ready()
    for key in waiting:  # only left when a parent is missing from the suite
        outcome.skipped[key] = "its parent is not part of the suite"
    outcome.report = _write_suite_report(report_suite or suite, out, outcome, command, started, report)
    if verbose:
        print(f"report: {outcome.report}", flush=True)
    return outcome
