"""Online update guards (issue #16): the paper's PF-GRPO / GRPO update against step-size guards and a shaped A_prog.

    python benchmarks/bench_online_guards.py [--jobs 2] [--report-only]

Runs (or resumes) the pilot suites ``benchmarks/suites/online-guards-<variant>.yml`` (``VARIANTS``)
(mw-ft's protocol on two of its tasks, seed 0, 320k env steps) into ``benchmarks/online-guards/<variant>``
and writes ``benchmarks/online_guards.md``: per variant, task and arm the start and final success, the
learning curve, and what the guards did per iteration (epochs run, KL early stops, approx KL, clip
fraction, the advantage's mean and std), read from each run's ``progress.csv``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import BENCHMARK_DIR, write_report  # noqa: E402

from pfrl_gym.zoo.benchmark.runs import read_diagnostics  # noqa: E402

VARIANTS = {
    "paper": "no guard, A_prog raw (the paper's update)",
    "step": "target_kl 0.02 + dual clip 3; A_prog raw",
    "shaped": "target_kl 0.02 + dual clip 3; A_prog - group mean, / group std, clipped to 3",
    "lr": "learning rate 2e-5 (zoo default 1e-4) + dual clip 3, all epochs; A_prog raw",
    "lr-shaped": "learning rate 2e-5 + dual clip 3; A_prog - group mean, / group std, clipped to 3",
    "prototype-diag": "lr rerun (GRPO and PF-GRPO) on the machine of the variants below, with dense-reward diagnostics",
    "failure-group": "as lr; failures toward the mean terminal of their group's successes (prototype without one)",
    "failure-none": "as lr; failures get A_prog = 0 (the progress term refines successes only)",
    "lambda-0.25": "as lr; lambda_prog 0.25",
    "uniform-groups": "as lr; A_prog only in groups where A_GRPO is 0 (all succeeded or all failed)",
    "horizon-5": "as lr; A_prog over 5 chunks, -1 + (V(t+5) - V(t)) / 5 (progress_horizon 5)",
    "targets-none": "as lr; the field trains failed rollouts only as contrastive negatives (failure_targets none)",
    "targets-upper": "as lr; a failure's chunk count to its terminal only bounds the distance (failure_targets upper)",
    "targets-none-centred": "as targets-none; A_prog minus its group mean (progress_baseline group)",
    "oracle-dense": (
        "as targets-none, but the progress term is the env's dense-reward change per chunk, unit std (an oracle)"
    ),
    "credit-0.5": "basketball + peg-insert-side, GRPO vs graded trajectory rewards (failure_credit 0.5, lambda_prog 0)",
}
ONLINE_ARMS = {"bc_grpo": "BC → GRPO", "bc_pf_grpo": "BC → PF-GRPO"}
#: progress.csv columns summarised per run (mean over its iterations)
ITERATION_KEYS = {
    "train/epochs": "epochs / iter",
    "train/early_stopped": "KL stops",
    "train/approx_kl": "approx KL",
    "train/clip_fraction": "clip fraction",
    "train/advantage_mean": "A mean",
    "train/advantage_std": "A std",
    "rollout/success_rate": "rollout success",
    "rollout/all_fail_groups": "all-fail groups",
    "progress/voc_failure": "VOC failures",
    "progress/dense_corr_failure": "V~dense, failures",
    "progress/dense_step_corr_failure": "ΔV~Δdense, failures",
    "progress/failure_ranking_corr": "failure ranking",
    "rollout/groups_with_signal": "groups with signal",
}


def suite_file(variant: str) -> Path:
    return BENCHMARK_DIR / "suites" / f"online-guards-{variant}.yml"


def out_dir(variant: str) -> Path:
    return BENCHMARK_DIR / "online-guards" / variant


def run_variant(variant: str, jobs: int) -> int:
    from pfrl_gym.zoo.cli import main

    argv = ["benchmark", "--suite", str(suite_file(variant)), "--out", str(out_dir(variant)), "--jobs", str(jobs)]
    return main(argv)


def records(variant: str) -> list[dict]:
    """The finished runs' ``result.json`` of one variant."""
    return [json.loads(p.read_text()) for p in sorted(out_dir(variant).glob("runs/*/*/seed*/result.json"))]


def summary_file(variant: str) -> Path:
    return out_dir(variant) / "summary.json"


def summarise(variant: str) -> list[dict]:
    """One row per online run of ``variant``: start, final, curve and the per-iteration means.

    Written to ``<variant>/summary.json`` whenever the runs are on disk and read back when they are
    not (run folders are not committed), so a report on a fresh checkout keeps every variant.
    """
    rows = []
    for record in sorted(records(variant), key=lambda r: (r["task"], r["arm"])):
        if record["arm"] not in ONLINE_ARMS:
            continue
        found = read_diagnostics(Path(record["run_path"]), tuple(ITERATION_KEYS))
        rows.append(
            {
                "task": record["task"],
                "arm": record["arm"],
                "start": record["parent_success"],
                "final": record["success"],
                "curve": record["curve"],
                "iteration_means": {k: found[k + ":mean"] for k in ITERATION_KEYS if k + ":mean" in found},
                "commit": record.get("commit"),
            }
        )
    if rows:
        summary_file(variant).write_text(json.dumps(rows, indent=1) + "\n")
    elif summary_file(variant).is_file():
        rows = json.loads(summary_file(variant).read_text())
    return rows


def curve_text(record: dict) -> str:
    steps, success = record["curve"]["steps"], record["curve"]["success"]
    return " → ".join(f"{s:.2f}" for s in success) + f" (at {', '.join(f'{k // 1000}k' for k in steps)})"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--report-only", action="store_true", help="only rewrite the report from finished runs")
    args = parser.parse_args()
    if not args.report_only:
        for variant in VARIANTS:
            if run_variant(variant, args.jobs) != 0:
                print(f"variant {variant}: some runs failed; the report shows the finished ones")
    header = "| variant | task | arm | start | final | final - start | " + " | ".join(ITERATION_KEYS.values()) + " |"
    lines = [header, "|---|---|---|---:|---:|---:|" + "---:|" * len(ITERATION_KEYS)]
    curves = []
    for variant in VARIANTS:
        for row in summarise(variant):
            task = row["task"].split("-", 1)[1].removesuffix("-v3")
            means = row["iteration_means"]
            cells = [f"{means[k]:.2f}" if k in means else "–" for k in ITERATION_KEYS]
            start, final = row["start"], row["final"]
            lines.append(
                f"| {variant} | {task} | {ONLINE_ARMS[row['arm']]} | {start:.2f} | {final:.2f} | "
                f"{final - start:+.2f} | " + " | ".join(cells) + " |"
            )
            curves.append(f"- {variant}, {task}, {ONLINE_ARMS[row['arm']]}: {curve_text(row)}")
    variants = "\n".join(
        f"- **{name}**: {what} (`{suite_file(name).relative_to(BENCHMARK_DIR.parent)}`)"
        for name, what in VARIANTS.items()
    )
    notes = BENCHMARK_DIR / "online-guards" / "notes.md"
    body = f"""
`python benchmarks/bench_online_guards.py --jobs 2` (runs reused from `benchmarks/online-guards/<variant>/runs`).

mw-ft's protocol (10 demos at noise 0.3, BC 3000 steps as the start, 320k env steps of 4 groups x 8
rollouts, deterministic success on the 50 variations at 6 points) on two of its tasks, seed 0 only:
a pilot that picks the suite's update, not a result. Variants:

{variants}

Per-iteration columns are means over the run's iterations (`progress.csv`): epochs run of 4, the
fraction of iterations whose epochs a KL early stop ended, the approx KL to the rollout policy, the
fraction of chunks outside the clip range, the mean and std of the advantage the surrogate saw.

{chr(10).join(lines)}

Learning curves (deterministic success at the evaluation steps; the first point is the BC start):

{chr(10).join(curves)}
"""
    if notes.is_file():
        body += "\n" + notes.read_text()
    write_report("online_guards.md", "Online guards: the paper's update vs step-size guards and a shaped A_prog", body)


if __name__ == "__main__":
    main()
