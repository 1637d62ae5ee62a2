"""One (task, arm, seed) run of a suite: its folder, how it executes (in any process) and the record it leaves.

::

    benchmarks/<suite>/runs/<EnvName>/
        demos/                          the task's demonstrations (Minari), shared by every arm and seed
        <arm>/seed<k>/
            result.json                 the record (written last: its presence means "done")
            error.txt                   the traceback of a failed attempt
            logs/<algo>/<EnvName>_1/    the ordinary pfrl-zoo run folder (plot, enjoy, resume it)

A run reads only files: its parent's ``result.json`` and model, the demos. So it runs the
same in a local process or on a Ray worker that sees the same (shared) folder.
"""

from __future__ import annotations

import csv
import json
import os
import time
import traceback
from collections.abc import Collection, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from huggingface_sb3 import EnvironmentName

from pfrl_gym.zoo.benchmark.suite import ARMS, Suite
from pfrl_gym.zoo.errors import ZooError
from pfrl_gym.zoo.evaluation import EVALUATE_AT_END_ONLY, read_success_curve
from pfrl_gym.zoo.provenance import git_commit

__all__ = [
    "RunKey",
    "RunRecord",
    "demos_dir",
    "execute_run",
    "read_diagnostics",
    "read_record",
    "run_dir",
    "write_record",
]

RESULT_FILE = "result.json"
ERROR_FILE = "error.txt"

#: progress.csv columns a record keeps (last value and run mean): what the summary explains results with
DIAGNOSTIC_KEYS = (
    "rollout/success_rate",
    "rollout/all_fail_groups",
    "rollout/uniform_groups",
    "rollout/mean_episode_length",
    "rollout/stopped_early",
    "progress/advantage_mean",
    "progress/advantage_std",
    "progress/voc_success",
    "progress/voc_failure",
    "progress/failures_scored",
    "train/approx_kl",
    "train/epochs",
    "train/early_stopped",
    "train/advantage_mean",
    "train/clip_fraction",
    "train/weight_mean",
    "train/weight_clipped_fraction",
    "train/imitated_fraction",
    "dataset/episodes",
    "time/rollout_s",
    "time/field_update_s",
    "time/scoring_s",
    "time/diagnostics_s",
    "time/policy_update_s",
    "time/update_s",
)

RunRecord = dict[str, Any]


@dataclass(frozen=True, order=True)
class RunKey:
    """``(task, arm, seed)``: one run of a suite."""

    task: str
    arm: str
    seed: int

    @property
    def parent(self) -> RunKey | None:
        parent = ARMS[self.arm].parent
        return RunKey(self.task, parent, self.seed) if parent is not None else None

    def __str__(self) -> str:
        return f"{self.task} {self.arm} seed {self.seed}"


def task_dir(out_dir: Path, task: str) -> Path:
    return Path(out_dir) / "runs" / str(EnvironmentName(task))


def demos_dir(out_dir: Path, task: str) -> Path:
    return task_dir(out_dir, task) / "demos"


def run_dir(out_dir: Path, key: RunKey) -> Path:
    return task_dir(out_dir, key.task) / key.arm / f"seed{key.seed}"


def read_record(out_dir: Path, key: RunKey, fingerprints: Collection[str] | None = None) -> RunRecord | None:
    """The record of a finished run (``None`` if absent, unreadable, or made with none of ``fingerprints``)."""
    path = run_dir(out_dir, key) / RESULT_FILE
    try:
        record = json.loads(path.read_text())
    except (OSError, ValueError):
        return None
    if isinstance(fingerprints, str):
        fingerprints = (fingerprints,)
    if fingerprints is not None and record.get("fingerprint") not in fingerprints:
        return None
    return record


def write_record(folder: Path, record: RunRecord) -> None:
    """Write ``folder/result.json`` atomically (a reader never sees half a record)."""
    temporary = folder / (RESULT_FILE + ".tmp")
    temporary.write_text(json.dumps(record, indent=1, default=float))
    os.replace(temporary, folder / RESULT_FILE)


def read_diagnostics(run_path: Path, keys: Sequence[str] = DIAGNOSTIC_KEYS) -> dict[str, float]:
    """``<key>`` (last value) and ``<key>:mean`` of ``keys`` in the run's ``progress.csv``."""
    path = run_path / "progress.csv"
    if not path.is_file():
        return {}
    with path.open() as file:
        rows = list(csv.DictReader(file))
    found: dict[str, float] = {}
    for key in keys:
        values = [float(row[key]) for row in rows if row.get(key) not in (None, "")]
        if values:
            found[key] = values[-1]
            found[f"{key}:mean"] = float(np.mean(values))
    return found


def _train_run(suite: Suite, key: RunKey, folder: Path, out_dir: Path, verbose: int, workers: int) -> RunRecord:
    """Train the arm through ``pfrl-zoo train`` and read its evaluations back."""
    from pfrl_gym.zoo.runs import TrainOptions
    from pfrl_gym.zoo.train import train

    arm = ARMS[key.arm]
    offline = arm.stage == "offline"
    steps = suite.offline_steps if offline else suite.online_steps
    parent = _parent_record(out_dir, key)
    options = TrainOptions(
        algo=arm.algo,
        env_id=key.task,
        n_timesteps=steps,
        log_folder=str(folder / "logs"),
        seed=key.seed,
        eval_freq=EVALUATE_AT_END_ONLY if offline else max(1, steps // suite.curve_points),
        eval_episodes=suite.eval_episodes,
        hyperparams=_with_workers(suite, key, workers),
        env_kwargs=dict(suite.env_kwargs),
        dataset=str(demos_dir(out_dir, key.task).resolve()) if offline else None,
        pretrained=parent["run_path"] if parent is not None else None,
        verbose=verbose,
    )
    result = train(options)
    try:
        curve = read_success_curve(result.run.path)
    except ValueError as error:
        raise ZooError(str(error)) from error
    steps_curve, success_curve = curve.steps, curve.success
    if parent is not None:  # the online run starts from exactly the parent's final policy
        steps_curve, success_curve = [0, *steps_curve], [parent["success"], *success_curve]
    return {
        "run_path": str(result.run.path.resolve()),
        "success": success_curve[-1],
        "episodes": curve.episodes,
        "steps": int(result.model.num_timesteps),
        "step_unit": "gradient steps" if offline else "env steps",
        "curve": {"steps": steps_curve, "success": success_curve},
        "eval_seconds": curve.eval_seconds,
        "diagnostics": read_diagnostics(result.run.path),
        "parent_success": parent["success"] if parent is not None else None,
        "task_success": curve.task_success,  # final success per task of a multi-task env (else empty)
    }


def _with_workers(suite: Suite, key: RunKey, workers: int) -> dict[str, Any]:
    """The arm's hyperparameters, with ``n_workers: auto`` of its zoo config resolved to ``workers``."""
    hyperparams = suite.arm_hyperparams(key.arm)
    algo = ARMS[key.arm].algo
    if algo is None:
        return hyperparams
    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.config import resolve_config
    from pfrl_gym.zoo.executors import with_worker_share

    config = resolve_config(get_algo(algo), key.task, overrides=hyperparams)
    return with_worker_share(hyperparams, config.hyperparams, workers)


def _parent_record(out_dir: Path, key: RunKey) -> RunRecord | None:
    if key.parent is None:
        return None
    record = read_record(out_dir, key.parent)
    if record is None:
        raise ZooError(f"{key} starts from {key.parent}, which has not finished")
    return record


def execute_run(
    suite: Suite, key: RunKey, out_dir: str, threads: int = 1, verbose: int = 0, workers: int = 1
) -> RunRecord:
    """Run ``key`` of ``suite`` into its folder under ``out_dir`` and return (and save) its record.

    ``workers``: the rollout workers ``n_workers: auto`` stands for in this run (its share of the
    CPUs beside the other runs); the episodes are the same for any value.

    A failure leaves ``error.txt`` (traceback) and no record, and re-raises. Safe to call in
    a fresh process (it sets torch's threads and imports what it needs).
    """
    import torch

    import pfrl_gym  # noqa: F401  (registers the envs in this process)

    torch.set_num_threads(threads)
    out = Path(out_dir)
    folder = run_dir(out, key)
    if folder.exists():  # an interrupted or outdated attempt: start over, keeping nothing stale
        import shutil

        shutil.rmtree(folder)
    folder.mkdir(parents=True)
    started = time.time()
    try:
        if ARMS[key.arm].stage == "progress":
            from pfrl_gym.zoo.benchmark.progress_quality import progress_quality_run

            body = progress_quality_run(suite, key, folder, _parent_record(out, key), demos_dir(out, key.task))
        else:
            body = _train_run(suite, key, folder, out, verbose, workers)
    except BaseException:
        (folder / ERROR_FILE).write_text(traceback.format_exc())
        raise
    record: RunRecord = {
        "suite": suite.name,
        "task": key.task,
        "arm": key.arm,
        "label": ARMS[key.arm].label,
        "seed": key.seed,
        "fingerprint": suite.fingerprint(key.arm, key.task),
        "commit": git_commit(Path(pfrl_gym.__file__).parent),
        "wall_seconds": time.time() - started,
        **body,
    }
    write_record(folder, record)
    return record
