"""The suite's report: ``results.md`` (tables and a plain summary), ``results.csv`` and PNG curves.

Verdicts compare the mean final success over seeds of a PF-RL arm with its baseline's:
a *win* (or *loss*) needs a difference larger than both 0.05 and the two arms' seed spread
combined (``sqrt(std_a^2 + std_b^2)``), otherwise it is a *tie*. With 3 seeds this is a
rough rule, not a significance test; the per-seed numbers are in ``results.csv``.
"""

from __future__ import annotations

import csv
import json
import math
import time
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from huggingface_sb3 import EnvironmentName  # noqa: E402

from pfrl_gym.zoo.benchmark.suite import ARMS, COMPARISONS, Suite  # noqa: E402
from pfrl_gym.zoo.provenance import provenance  # noqa: E402

__all__ = ["RESULTS_CSV", "RESULTS_MD", "verdict", "write_report"]

RESULTS_MD = "results.md"
RESULTS_CSV = "results.csv"
CSV_COLUMNS = (
    "task",
    "arm",
    "seed",
    "success",
    "parent_success",
    "steps",
    "step_unit",
    "wall_seconds",
    "eval_seconds",
    "train_seconds",
    "voc_heldout",
    "task_success",
    "commit",
)
MIN_EFFECT = 0.05
PER_TASK_HEADING = "Final success rate per task of a multi-task env"
OFFLINE_COLORS = {"bc": "gray", "pf_awr": "black"}  # the online arms take the colour cycle


def verdict(a: np.ndarray, b: np.ndarray) -> str:
    """``wins`` / ``loses`` / ``ties``: ``a`` against ``b`` by the rule of the module docstring."""
    difference = float(np.mean(a) - np.mean(b))
    threshold = max(MIN_EFFECT, math.hypot(float(np.std(a)), float(np.std(b))))
    if difference > threshold:
        return "wins"
    if difference < -threshold:
        return "loses"
    return "ties"


def _train_seconds(record: Mapping[str, Any]) -> float:
    eval_seconds = record.get("eval_seconds", float("nan"))
    return record["wall_seconds"] - (eval_seconds if np.isfinite(eval_seconds) else 0.0)


def _by(records: Mapping[Any, Mapping[str, Any]], task: str, arm: str) -> list[Mapping[str, Any]]:
    return sorted((r for r in records.values() if r["task"] == task and r["arm"] == arm), key=lambda r: r["seed"])


def _cell(values: list[float], digits: int = 2) -> str:
    values = [v for v in values if np.isfinite(v)]
    if not values:
        return "–"
    return f"{np.mean(values):.{digits}f} ± {np.std(values):.{digits}f}"


def _write_csv(path: Path, records: Mapping[Any, Mapping[str, Any]]) -> None:
    with path.open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=CSV_COLUMNS, extrasaction="ignore")
        writer.writeheader()
        for record in sorted(records.values(), key=lambda r: (r["task"], list(ARMS).index(r["arm"]), r["seed"])):
            per_task = json.dumps(record["task_success"]) if record.get("task_success") else ""
            writer.writerow({**record, "train_seconds": _train_seconds(record), "task_success": per_task})


def _learning_curves(suite: Suite, path: Path, task: str, records: Mapping[Any, Mapping[str, Any]]) -> Path | None:
    """Success vs env steps of every online arm (mean and seed range); offline arms as levels at step 0."""
    figure, axes = plt.subplots(figsize=(7, 4.5))
    drawn = 0
    for arm in suite.arms:
        runs = [r for r in _by(records, task, arm) if "curve" in r]
        if not runs:
            continue
        if ARMS[arm].stage == "offline":
            level = np.mean([r["success"] for r in runs])
            color = OFFLINE_COLORS.get(arm, "gray")
            axes.axhline(level, linestyle=":", linewidth=1.2, color=color, label=ARMS[arm].label)
            drawn += 1
            continue
        steps = np.asarray(runs[0]["curve"]["steps"], dtype=float)
        curves = [r["curve"]["success"] for r in runs if len(r["curve"]["success"]) == len(steps)]
        success = np.asarray(curves, dtype=float)
        (line,) = axes.plot(steps, success.mean(0), marker="o", label=ARMS[arm].label)
        axes.fill_between(steps, success.min(0), success.max(0), color=line.get_color(), alpha=0.15)
        drawn += 1
    if not drawn:
        plt.close(figure)
        return None
    axes.set_xlabel("env steps (online arms; offline arms as dotted levels)")
    axes.set_ylabel("success rate (deterministic evaluation)")
    axes.set_ylim(-0.02, 1.02)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=7)
    axes.set_title(f"{task}: mean over {len(suite.seeds)} seeds (band: min-max)")
    figure.savefig(path, dpi=110, bbox_inches="tight")
    plt.close(figure)
    return path


def _value_curves(out: Path, path: Path, task: str, records: Mapping[Any, Mapping[str, Any]]) -> Path | None:
    """The PF-AWR field along three demonstrations of seed 0 (``pfrl-zoo plot value``)."""
    from pfrl_gym.zoo.benchmark.runs import demos_dir
    from pfrl_gym.zoo.plot import plot_value

    runs = _by(records, task, "pf_awr")
    if not runs:
        return None
    try:
        plot_value(runs[0]["run_path"], path, dataset=str(demos_dir(out, task).resolve()), episodes=(0, 1, 2))
    except Exception as error:  # noqa: BLE001  (a missing picture must not lose the tables)
        print(f"value curve of {task} not drawn: {error}")
        return None
    plt.close("all")
    return path


def _span(out: Path, records: Mapping[Any, Mapping[str, Any]]) -> str:
    """``; made between 01:37 and 03:50 UTC (133 min)``: from the first run's start to the last one's end."""
    from pfrl_gym.zoo.benchmark.runs import RESULT_FILE, RunKey, run_dir

    ends, starts = [], []
    for record in records.values():
        path = run_dir(out, RunKey(record["task"], record["arm"], record["seed"])) / RESULT_FILE
        if path.is_file():
            ends.append(path.stat().st_mtime)
            starts.append(ends[-1] - record["wall_seconds"])
    if not ends:
        return ""
    first, last = (time.strftime("%Y-%m-%d %H:%M", time.gmtime(t)) for t in (min(starts), max(ends)))
    return f"; made between {first} and {last} UTC ({(max(ends) - min(starts)) / 60:.0f} min of wall time)"


def _demo_summaries(suite: Suite, out: Path) -> dict[str, dict[str, Any]]:
    """``dataset_summary`` of each task's demonstrations that exist under ``out``."""
    from pfrl_gym.data.demos import dataset_summary
    from pfrl_gym.zoo.benchmark.runs import demos_dir

    return {task: dataset_summary(demos_dir(out, task)) for task in suite.tasks if demos_dir(out, task).exists()}


def _demo_table(suite: Suite, summaries: Mapping[str, Mapping[str, Any]]) -> list[str]:
    lines = ["| task | action noise | episodes | expert success | steps |", "|---|---:|---:|---:|---:|"]
    for task, summary in summaries.items():
        lines.append(
            f"| {task} | {suite.noise_for(task):g} | {summary['episodes']} | {summary['success_rate']:.2f} | "
            f"{summary['steps']} |"
        )
        if len(summary["task_success"]) > 1:  # a multi-task env: its tasks' shares, one row each
            for name, (count, succeeded) in summary["task_success"].items():
                lines.append(f"| ↳ {name} | | {count} | {succeeded / count:.2f} | |")
    return lines


def _success_table(suite: Suite, records: Mapping[Any, Mapping[str, Any]]) -> list[str]:
    arms = [arm for arm in suite.arms if ARMS[arm].stage != "progress"]
    lines = ["| task | " + " | ".join(ARMS[arm].label for arm in arms) + " |", "|---|" + "---:|" * len(arms)]
    for task in suite.tasks:
        cells = [_cell([r["success"] for r in _by(records, task, arm)]) for arm in arms]
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    return lines


def _task_success_table(suite: Suite, records: Mapping[Any, Mapping[str, Any]]) -> list[str]:
    """Final success per task of each multi-task env (one policy on all its tasks); empty if there is none."""
    arms = [arm for arm in suite.arms if ARMS[arm].stage != "progress"]
    lines: list[str] = []
    for task in suite.tasks:
        runs = [r for arm in arms for r in _by(records, task, arm) if r.get("task_success")]
        names = list(dict.fromkeys(name for r in runs for name in r["task_success"]))
        if not names:
            continue
        lines += [f"{task}: one policy per arm and seed on all {len(names)} tasks", ""]
        lines += ["| task | " + " | ".join(ARMS[arm].label for arm in arms) + " |", "|---|" + "---:|" * len(arms)]
        for name in names:
            cells = [
                _cell([r["task_success"][name] for r in _by(records, task, arm) if name in r.get("task_success", {})])
                for arm in arms
            ]
            lines.append(f"| {name} | " + " | ".join(cells) + " |")
        lines.append("")
    return lines


def _time_table(suite: Suite, records: Mapping[Any, Mapping[str, Any]]) -> list[str]:
    arms = [arm for arm in suite.arms if ARMS[arm].stage != "progress"]
    lines = [
        "| task | " + " | ".join(ARMS[arm].label for arm in arms) + " | PF-GRPO / GRPO |",
        "|---|" + "---:|" * (len(arms) + 1),
    ]
    for task in suite.tasks:
        cells = [_cell([_train_seconds(r) for r in _by(records, task, arm)], 0) for arm in arms]
        pf = [_train_seconds(r) for r in _by(records, task, "bc_pf_grpo")]
        base = [_train_seconds(r) for r in _by(records, task, "bc_grpo")]
        ratio = f"{np.mean(pf) / np.mean(base):.2f}" if pf and base else "–"
        lines.append(f"| {task} | " + " | ".join(cells) + f" | {ratio} |")
    return lines


def steps_to_reach(curve: Mapping[str, Any], level: float) -> int | None:
    """The first evaluation step at which a run's curve reaches ``level`` (``None``: never)."""
    for step, success in zip(curve["steps"], curve["success"], strict=True):
        if success >= level:
            return int(step)
    return None


def _steps_text(steps: float) -> str:
    return f"{steps / 1000:.0f}k" if steps >= 1000 else f"{steps:.0f}"


def _fine_tuning_table(suite: Suite, records: Mapping[Any, Mapping[str, Any]]) -> list[str]:
    """Per task and online arm: the start (its parent's final success), the end, the change, env steps to
    the suite's ``reach_level``."""
    arms = [arm for arm in suite.arms if ARMS[arm].stage == "online"]
    if not arms:
        return []
    lines = [
        f"| task | arm | start | final | final - start | worst seed's drop | env steps to {suite.reach_level} |",
        "|---|---|---:|---:|---:|---:|---:|",
    ]
    # per arm, each task's (mean start, mean final): the "all tasks" row averages these task means, so a task
    # run on more seeds than the others does not weigh more
    task_means: dict[str, list[tuple[float, float]]] = {arm: [] for arm in arms}
    for task in suite.tasks:
        for arm in arms:
            runs = [r for r in _by(records, task, arm) if r.get("parent_success") is not None]
            if not runs:
                continue
            start = [r["parent_success"] for r in runs]
            final = [r["success"] for r in runs]
            task_means[arm].append((float(np.mean(start)), float(np.mean(final))))
            change = [f - s for f, s in zip(final, start, strict=True)]
            reached = [steps for r in runs if (steps := steps_to_reach(r["curve"], suite.reach_level)) is not None]
            reach = (
                f"{_steps_text(np.mean(reached))} ({len(reached)}/{len(runs)} seeds)"
                if reached
                else f"– (0/{len(runs)})"
            )
            lines.append(
                f"| {task} | {ARMS[arm].label} | {_cell(start)} | {_cell(final)} | {np.mean(change):+.2f} | "
                f"{min(change):+.2f} | {reach} |"
            )
    means = []
    for arm, per_task in task_means.items():
        if per_task:
            start, final = np.mean(per_task, axis=0)
            means.append(
                f"| all tasks (mean of {len(per_task)} task means) | {ARMS[arm].label} | {start:.2f} | {final:.2f} | "
                f"{final - start:+.2f} | | |"
            )
    return lines + means


def _diagnostics_table(suite: Suite, records: Mapping[Any, Mapping[str, Any]]) -> list[str]:
    columns = (
        ("rollout/all_fail_groups:mean", "all-fail groups (mean)"),
        ("rollout/uniform_groups:mean", "uniform groups (mean)"),
        ("rollout/success_rate:mean", "rollout success (mean)"),
        ("rollout/mean_episode_length", "episode length (last)"),
        ("rollout/stopped_early:mean", "stopped early (mean)"),
        ("progress/advantage_std:mean", "A_prog std (mean)"),
        ("progress/voc_failure", "VOC failures (last)"),
        ("progress/voc_success", "VOC successes (last)"),
        ("train/clip_fraction:mean", "clip fraction (mean)"),
        ("train/approx_kl:mean", "approx KL (mean)"),
        ("train/epochs:mean", "epochs/iter (mean)"),
        ("train/early_stopped:mean", "KL-stopped iters"),
        ("train/advantage_mean:mean", "A mean (mean)"),
        ("time/rollout_s:mean", "rollout s/iter"),
        ("time/field_update_s:mean", "field update s/iter"),
        ("time/policy_update_s:mean", "policy update s/iter"),
    )
    lines = ["| task | arm | " + " | ".join(name for _, name in columns) + " |", "|---|---|" + "---:|" * len(columns)]
    for task in suite.tasks:
        for arm in suite.arms:
            if ARMS[arm].stage != "online":
                continue
            runs = _by(records, task, arm)
            if not runs:
                continue
            cells = [_cell([r["diagnostics"].get(key, float("nan")) for r in runs]) for key, _ in columns]
            lines.append(f"| {task} | {ARMS[arm].label} | " + " | ".join(cells) + " |")
    return lines


def _progress_table(suite: Suite, records: Mapping[Any, Mapping[str, Any]]) -> list[str]:
    if "progress_heads" not in suite.arms:
        return []
    lines = [
        "| task | head | VOC held-out experts | VOC BC failures | corr(V, env reward) on failures |",
        "|---|---|---:|---:|---:|",
    ]
    for task in suite.tasks:
        runs = _by(records, task, "progress_heads")
        heads = list(runs[0]["scores"]) if runs else []
        for head in heads:
            cells = [
                _cell([r["scores"][head][metric] for r in runs])
                for metric in ("voc_heldout", "voc_failures", "reward_corr_failures")
            ]
            lines.append(f"| {task} | {head} | " + " | ".join(cells) + " |")
    return lines


def _summary(suite: Suite, records: Mapping[Any, Mapping[str, Any]]) -> list[str]:
    lines = []
    for pf_arm, base_arm, what in COMPARISONS:
        if pf_arm not in suite.arms or base_arm not in suite.arms:
            continue
        parts = []
        for task in suite.tasks:
            a = np.array([r["success"] for r in _by(records, task, pf_arm)])
            b = np.array([r["success"] for r in _by(records, task, base_arm)])
            if not len(a) or not len(b):
                continue
            parts.append(f"{task} {verdict(a, b)} ({a.mean():.2f} vs {b.mean():.2f}, {a.mean() - b.mean():+.2f})")
        if parts:
            lines.append(f"- **{what}**: " + "; ".join(parts) + ".")
    return lines


def write_report(
    suite: Suite,
    out: Path,
    records: Mapping[Any, Mapping[str, Any]],
    failed: Mapping[Any, str],
    skipped: Mapping[Any, str],
    command: str,
    started: float,
    report: Path | None = None,
) -> Path:
    """Write the report and return its path.

    :param out: the suite's folder (its runs and demos).
    :param report: the markdown file (default ``<out>/results.md``); the CSV and the PNGs go
        beside it, named after its stem (``results.csv``, ``curves_<Env>.png``; for
        ``offline.md``: ``offline.csv``, ``offline_curves_<Env>.png``).
    """
    report = Path(report) if report is not None else out / RESULTS_MD
    folder, stem = report.parent, report.stem
    prefix = "" if stem == Path(RESULTS_MD).stem else f"{stem}_"
    folder.mkdir(parents=True, exist_ok=True)
    _write_csv(folder / f"{stem}.csv", records)
    pictures = []
    for task in suite.tasks:
        name = EnvironmentName(task)
        for picture in (
            _learning_curves(suite, folder / f"{prefix}curves_{name}.png", task, records),
            _value_curves(out, folder / f"{prefix}value_{name}.png", task, records) if "pf_awr" in suite.arms else None,
        ):
            if picture is not None:
                pictures.append(picture)
    problems = [f"- FAILED {key}: {message}" for key, message in sorted(failed.items())]
    problems += [f"- skipped {key}: {reason}" for key, reason in sorted(skipped.items())]
    run_minutes = sum(r["wall_seconds"] for r in records.values()) / 60
    span = _span(out, records)
    commits = sorted({str(r.get("commit", "unknown")) for r in records.values()})
    per_task = _task_success_table(suite, records)
    fine_tuning = _fine_tuning_table(suite, records)
    summaries = _demo_summaries(suite, out)
    multi_task = bool(per_task) or any(len(summary["task_success"]) > 1 for summary in summaries.values())
    body = [
        f"# Benchmark suite `{suite.name}`",
        "",
        provenance(command),
        f"- wall time of this invocation: {(time.time() - started) / 60:.1f} min; "
        f"all runs together: {run_minutes:.1f} run-minutes{span}",
        f"- code of the runs (commit of each run's pfrl_gym, in results.csv): {', '.join(commits) or '–'}",
        "",
        suite.description.strip(),
        "",
        f"Protocol: {suite.demos} scripted-expert demonstrations per env id"
        + (" (a multi-task env's are shared among its tasks, see the table of demonstrations)" if multi_task else "")
        + " at action noise "
        + ", ".join(sorted({f"{suite.noise_for(task):g}" for task in suite.tasks}))
        + (" (per task, see the table of demonstrations)" if isinstance(suite.demo_noise, Mapping) else "")
        + "; "
        f"offline arms {suite.offline_steps} gradient steps, online arms and PPO {suite.online_steps} env steps; "
        f"seeds {list(suite.seeds)}; evaluation "
        + ("each Meta-World task variation once" if suite.eval_episodes is None else f"{suite.eval_episodes} episodes")
        + " (non-Meta-World envs: 20 seeded episodes unless set), deterministic actions. "
        "Hyperparameters: the zoo configs of each algorithm for the task"
        + (f", overridden by {dict(suite.hyperparams)}" if suite.hyperparams else "")
        + ".",
        "",
        "## Summary",
        "",
        *(_summary(suite, records) or ["(no comparison has both arms yet)"]),
        "",
        f"Verdict rule: a difference counts when it exceeds both {MIN_EFFECT} and the seeds' combined std.",
        "",
        "## Demonstrations (shared by every arm and seed)",
        "",
        *_demo_table(suite, summaries),
        "",
        "## Final success rate (mean ± std over seeds)",
        "",
        *_success_table(suite, records),
        "",
        *([f"## {PER_TASK_HEADING} (mean ± std over seeds)", "", *per_task] if per_task else []),
        *(
            [
                "## Online fine-tuning: start, end, and env steps to "
                f"{suite.reach_level} (mean over seeds; steps to {suite.reach_level}: over the seeds that got there)",
                "",
                *fine_tuning,
                "",
            ]
            if fine_tuning
            else []
        ),
        "## Training time (seconds per run, evaluation excluded)",
        "",
        *_time_table(suite, records),
        "",
        "## Online diagnostics (from each run's progress.csv)",
        "",
        *_diagnostics_table(suite, records),
        "",
    ]
    progress = _progress_table(suite, records)
    if progress:
        body += ["## Progress signal quality", "", *progress, ""]
    if problems:
        body += ["## Runs that did not finish", "", *problems, ""]
    body += ["## Pictures", "", *[f"![{p.stem}]({p.name})" for p in pictures], ""]
    report.write_text("\n".join(body))
    return report
