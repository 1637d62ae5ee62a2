"""Probe (issue #16): in a mixed group, does A_prog rank the rollouts the way success does?

    python benchmarks/probes/mixed_group_ranking.py [--tasks handle-pull-side-v3 ...] [--seeds 0 1 2] [--batches 2]

In ``benchmarks/mw-ft-competent`` PF-GRPO won where most groups of 8 all succeed (A_GRPO = 0, A_prog is the
only signal) and lost on handle-pull-side, whose groups are mostly mixed. In a mixed group A_GRPO already
says which rollouts succeeded; A_prog (eq. progress_advantage: successes toward their own terminal,
failures toward the task prototype) is added per chunk. This probe asks whether that addition agrees
with the success split or fights it. From the BC start of ``benchmarks/mw-ft-competent`` (each seed),
with the zoo's PF-GRPO config, after the field's warm-up, ``--batches`` iterations of rollouts
(4 groups x 8, group seeds no run of the suite used), scored as PF-GRPO scores them. Per task:

- ``mixed``: the share of groups with both outcomes;
- ``AUC mean``: over the (success, failure) pairs of each mixed group, the fraction in which the
  success has the larger mean A_prog per chunk (1: A_prog agrees with A_GRPO, 0.5: unrelated);
- ``AUC sum``: the same for the episode's summed A_prog (what a per-episode credit would see);
- ``A_prog success / failure``: mean per chunk, mixed groups only;
- ``loss share of failures``: the failures' share of the surrogate's chunks in mixed groups
  (per-chunk mean aggregation), i.e. how much of a mixed group's update their A_prog steers;
- ``within-episode std / |A_GRPO|``: the per-chunk std of A_prog inside an episode against the size of
  the episode's A_GRPO: above 1, a chunk's sign is set by A_prog, not by the episode's outcome;
- all-success groups (A_GRPO = 0, A_prog is the whole update): ``length corr``, the rank correlation
  over each group's rollouts between their mean A_prog and their shortness (minus episode length), and
  ``within / between``, the mean within-episode std of A_prog over the std of the episode means across
  the group: how much of a chunk's A_prog is the episode's ranking and how much is jitter.

Writes ``benchmarks/probes/mixed_group_ranking.md``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from _report import write_report  # noqa: E402
from _start import pf_grpo_from_bc  # noqa: E402

from pfrl_gym.algos.pf_grpo import PFGRPO, grpo_advantages  # noqa: E402
from pfrl_gym.data import Trajectory  # noqa: E402
from pfrl_gym.progress import advantages_from_values  # noqa: E402
from pfrl_gym.progress.metrics import rank_correlation  # noqa: E402

RUNS = Path(__file__).resolve().parents[1] / "mw-ft-competent" / "runs"
TASKS = ("handle-pull-side-v3", "handle-press-side-v3", "door-open-v3", "handle-pull-v3")


def bc_model(task: str, seed: int) -> Path:
    env_name = f"pfrl_gym-MetaWorld-{task}"
    return next((RUNS / env_name / "bc" / f"seed{seed}" / "logs" / "bc").glob(f"{env_name}_*/{env_name}.zip"))


def pair_auc(success_scores: list[float], failure_scores: list[float]) -> list[float]:
    """1 / 0.5 / 0 for each (success, failure) pair: the success scores higher / equal / lower."""
    return [float(s > f) + 0.5 * float(s == f) for s in success_scores for f in failure_scores]


def _summary(values: list[float], statistic) -> float:
    """``statistic`` of ``values``; NaN when there are none (no group of that kind in the batches)."""
    return float(statistic(values)) if values else float("nan")


def score_batch(model: PFGRPO) -> dict[str, list[float]]:
    """One iteration's rollouts scored as PF-GRPO scores them; per-pair and per-episode statistics."""
    episodes, stats, _, _ = model.collect_and_score()
    model.iteration += 1
    scored = [Trajectory(e.features, e.success, e.task) for e in episodes]
    values = model.progress_field.trajectory_values(scored)
    progress = advantages_from_values(values, [e.num_steps for e in episodes], stride=1)
    group_advantage = grpo_advantages(stats.successes).reshape(-1)
    mixed = stats.mixed_groups
    keys = ("mixed", "auc_mean", "auc_sum", "succ", "fail", "share", "ratio", "length_corr", "within_between")
    out: dict[str, list[float]] = {k: [] for k in keys}
    out["mixed"] = [float(m) for m in mixed]
    out["rate"] = [float(stats.successes.mean())]
    for group in np.flatnonzero(mixed):
        members = [j for j, e in enumerate(episodes) if e.group == group]
        wins = [j for j in members if episodes[j].success]
        losses = [j for j in members if not episodes[j].success]
        out["auc_mean"] += pair_auc([progress[j].mean() for j in wins], [progress[j].mean() for j in losses])
        out["auc_sum"] += pair_auc([progress[j].sum() for j in wins], [progress[j].sum() for j in losses])
        out["succ"] += [float(progress[j].mean()) for j in wins]
        out["fail"] += [float(progress[j].mean()) for j in losses]
        chunks = np.array([len(progress[j]) for j in members], dtype=float)
        out["share"].append(float(sum(len(progress[j]) for j in losses) / chunks.sum()))
        out["ratio"] += [float(progress[j].std() / abs(group_advantage[j])) for j in members]
    for group in np.flatnonzero(stats.successes.all(axis=1)):
        members = [j for j, e in enumerate(episodes) if e.group == group]
        means = np.array([progress[j].mean() for j in members])
        lengths = np.array([episodes[j].num_steps for j in members], dtype=float)
        if np.ptp(lengths) > 0 and np.ptp(means) > 0:
            out["length_corr"].append(rank_correlation(means, -lengths))
        if np.std(means) > 0:
            out["within_between"].append(float(np.mean([progress[j].std() for j in members]) / np.std(means)))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--batches", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = [
        "| task | seed | rollout success | mixed | AUC mean | AUC sum | A_prog success / failure | "
        "loss share of failures | within-episode std / abs(A_GRPO) | all-success groups: length corr | "
        "within / between |",
        "|---|---:|---:|---:|---:|---:|---|---:|---:|---:|---:|",
    ]
    for task in args.tasks:
        env_id = f"pfrl_gym/MetaWorld-{task}"
        for seed in args.seeds:
            model = pf_grpo_from_bc(bc_model(task, seed), env_id, seed=seed)
            merged: dict[str, list[float]] = {}
            for _ in range(args.batches):
                batch = score_batch(model)
                for key, value in batch.items():
                    merged.setdefault(key, []).extend(value)
            model.group_env.close()

            mean = {key: _summary(values, np.mean) for key, values in merged.items()}
            median = {key: _summary(values, np.median) for key, values in merged.items()}
            rows.append(
                f"| {task} | {seed} | {mean['rate']:.2f} | {mean['mixed']:.2f} | {mean['auc_mean']:.2f} | "
                f"{mean['auc_sum']:.2f} | {mean['succ']:+.2f} / {mean['fail']:+.2f} | {mean['share']:.2f} | "
                f"{median['ratio']:.2f} | {mean['length_corr']:.2f} | {median['within_between']:.2f} |"
            )
            print(rows[-1], flush=True)
    body = f"""
`python benchmarks/probes/mixed_group_ranking.py {" ".join(sys.argv[1:])}`

{__doc__.split(chr(10) + chr(10), 1)[1].strip()}

``within-episode std / abs(A_GRPO)`` is a median over the episodes of the mixed groups, ``within / between``
a median over the all-success groups; "nan": no group of that kind in the batches.

{chr(10).join(rows)}
"""
    write_report("probes/mixed_group_ranking.md", "A_prog against the success split in mixed groups (issue #16)", body)


if __name__ == "__main__":
    main()
