"""How much the per-chunk progress advantage says about each chunk, on a fine-tuned policy's own rollouts (issue #16).

    python benchmarks/bench_progress_signal.py [--variant prototype-diag] [--iterations 2] [--extra-updates 0 100 300]

Loads the final PF-GRPO model of each task of an online-guards pilot variant
(``benchmarks/online-guards/<variant>/runs/<task>/bc_pf_grpo/seed0``, written by
``bench_online_guards.py``), collects ``--iterations`` fresh iterations of its groups (reset seeds
the run never used) and scores every rollout with the run's own field:

- ``A_prog`` per chunk (eq. progress_advantage) on successes (own terminal) and failures (task
  prototype, and the mean terminal of the group's successes: ``failure_goal="group"``), its std
  against ``A_GRPO``'s;
- how the values follow Meta-World's dense reward, a hand-made progress level the field never sees
  (:func:`pfrl_gym.algos.pf_grpo.dense_reward_agreement`): along each rollout (levels) and chunk by
  chunk (changes);
- the field's calibration on the rollouts' own terminals, ``|V_bar(o_t, o_T) + (T - t)|``;
- the same after ``--extra-updates`` more field updates on the buffer with these rollouts added
  (does a better-trained field give a cleaner per-chunk signal?), and with ``--refit N`` for new
  fields trained N updates on the run's buffer, on the policy's features or on standardised raw
  observations (is the signal limited by what the field reads?).

Writes ``benchmarks/progress_signal.md``.
"""

from __future__ import annotations

import argparse
import copy
import sys
import time
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import BENCHMARK_DIR, write_report  # noqa: E402

from pfrl_gym.algos.pf_grpo import PFGRPO, dense_reward_agreement, grpo_advantages  # noqa: E402
from pfrl_gym.data import Trajectory  # noqa: E402
from pfrl_gym.progress import FAILURE_TARGETS, ProgressField, advantages_from_values  # noqa: E402

#: reset-seed iterations far past any run's (a run of 320k env steps has about 40)
FRESH_ITERATION = 10_000


def final_model(variant: str, task_dir: Path) -> Path:
    models = sorted((task_dir / "bc_pf_grpo" / "seed0" / "logs" / "pf_grpo").glob("*/*.zip"))
    models = [m for m in models if m.name != "best_model.zip"]
    if not models:
        raise SystemExit(f"no final PF-GRPO model under {task_dir}: run bench_online_guards.py (variant {variant})")
    return models[-1]


def own_terminal_errors(field, episode, encoder=None) -> np.ndarray:
    """``|V_bar(o_t, o_T) + (T - t)|`` for ``t = 0 .. T`` of one rollout (chunks to its own terminal)."""
    rows = episode.features if encoder is None else episode.observations
    values = field.value(rows, rows[-1], encoder, target=True)
    return np.abs(values + np.arange(len(values))[::-1])


def own_terminal_error(field, episodes, encoder=None) -> float:
    """Mean of :func:`own_terminal_errors` over the rollouts."""
    return float(np.mean([own_terminal_errors(field, episode, encoder).mean() for episode in episodes]))


class Standardised:
    """Raw flat observations standardised by the mean and std of the field's buffer (an encoder)."""

    def __init__(self, observations: np.ndarray):
        self.mean = torch.as_tensor(observations.mean(axis=0))
        self.std = torch.as_tensor(observations.std(axis=0) + 1e-3)

    def __call__(self, observations) -> torch.Tensor:
        return (torch.as_tensor(observations, dtype=torch.float32) - self.mean) / self.std


def refit(model, encoder, feature_dim: int, updates: int, **overrides):
    """A new field of the run's configuration (``overrides`` changed) trained ``updates`` steps on the run's buffer."""
    source = model.progress_field
    config = dict(source.config.__dict__)
    config.update(feature_dim=feature_dim, seed=config["seed"] + 1, **overrides)
    field = ProgressField(**config)
    for observations, success, task in source.buffer.trajectories():
        field.add(Trajectory(observations, success, task))
    for _ in range(updates):
        field.update(model.pf_batch_size, encoder)
    return field


def refit_specs(model, args) -> list[tuple[str, object, int, dict]]:
    """``(label, encoder, feature_dim, field overrides)`` of each new field ``--refit`` trains: one per
    ``--refit-failure-targets`` option on the policy features, else the policy features and the
    standardised raw observations."""
    policy = (model._encoder(), model.progress_field.feature_dim)
    if args.refit_failure_targets:
        return [
            (f"policy features, failure_targets={targets}", *policy, {"failure_targets": targets})
            for targets in args.refit_failure_targets
        ]
    observations = np.concatenate([obs for obs, _, _ in model.progress_field.buffer.trajectories()])
    return [
        ("policy features", *policy, {}),
        ("standardised raw observations", Standardised(observations), observations.shape[1], {}),
    ]


def signal_row(label: str, field, episodes, stats, failure_goal: str, encoder=None) -> str:
    """One table row; ``encoder`` given: the field reads the rollouts' observations through it, not their features."""
    scored = [Trajectory(e.features if encoder is None else e.observations, e.success, e.task) for e in episodes]
    groups = [e.group for e in episodes] if failure_goal == "group" else None
    values = field.trajectory_values(scored, encoder, groups)
    progress = advantages_from_values(values, [e.num_steps for e in episodes], stride=1)
    agreement = dense_reward_agreement(episodes, values)
    grpo = np.repeat(grpo_advantages(stats.successes).reshape(-1), [e.num_steps for e in episodes])
    failed = [p for p, e in zip(progress, episodes, strict=True) if not e.success]
    succeeded = [p for p, e in zip(progress, episodes, strict=True) if e.success]

    def spread(parts: list[np.ndarray]) -> str:
        return f"{np.concatenate(parts).mean():+.2f} ± {np.concatenate(parts).std():.2f}" if parts else "–"

    def cell(key: str) -> str:
        return f"{agreement[key]:.2f}" if key in agreement else "–"

    return (
        f"| {label} | {failure_goal} | {spread(succeeded)} | {spread(failed)} | {grpo.std():.2f} | "
        f"{cell('progress/dense_corr_success')} | {cell('progress/dense_step_corr_success')} | "
        f"{cell('progress/dense_corr_failure')} | {cell('progress/dense_step_corr_failure')} | "
        f"{cell('progress/failure_ranking_corr')} | {own_terminal_error(field, episodes, encoder):.1f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--variant", default="prototype-diag")
    parser.add_argument("--iterations", type=int, default=2)
    parser.add_argument("--extra-updates", type=int, nargs="*", default=[0, 100, 300])
    parser.add_argument("--refit", type=int, default=0, help="also train new fields this many updates (0: none)")
    parser.add_argument(
        "--refit-failure-targets",
        nargs="*",
        default=[],
        choices=FAILURE_TARGETS,
        help="instead of the raw-observation refit, refit on the policy features once per failure_targets option",
    )
    parser.add_argument("--output", default="progress_signal.md", help="report file under benchmarks/")
    args = parser.parse_args()
    torch.set_num_threads(1)
    runs = BENCHMARK_DIR / "online-guards" / args.variant / "runs"
    lines = [
        "| task, field | failure goal | A_prog successes (mean ± std) | A_prog failures | A_GRPO std | "
        "V~dense successes | ΔV~Δdense successes | V~dense failures | ΔV~Δdense failures | failure ranking | "
        "own-terminal error (chunks) |",
        "|---|---|---:|---:|---:|---:|---:|---:|---:|---:|---:|",
    ]
    for task_dir in sorted(runs.iterdir()):
        path = final_model(args.variant, task_dir)
        model = PFGRPO.load(path, device="cpu")
        task = task_dir.name.split("-", 2)[2].removesuffix("-v3")
        collected = [model.group_env.collect_episodes(model._act, FRESH_ITERATION + k) for k in range(args.iterations)]
        episodes = [e for batch, _ in collected for e in batch]
        for k, (batch, _) in enumerate(collected):  # groups of different iterations stay apart
            for e in batch:
                e.group += k * model.n_groups
        stats = copy.copy(collected[0][1])
        stats.successes = np.concatenate([s.successes for _, s in collected])
        rate = float(stats.successes.mean())
        print(f"{task}: {len(episodes)} rollouts, success {rate:.2f}")
        lines.append(f"| **{task}** ({len(episodes)} rollouts, success {rate:.2f}) | | | | | | | | | | |")
        for extra in args.extra_updates:
            field = copy.deepcopy(model.progress_field)
            start = time.perf_counter()
            if extra:
                for e in episodes:
                    field.add(Trajectory(e.observations, e.success, e.task))
                for _ in range(extra):
                    field.update(model.pf_batch_size, model._encoder())
            label = f"run's field + {extra} updates ({time.perf_counter() - start:.0f} s)" if extra else "run's field"
            for failure_goal in ("prototype", "group"):
                lines.append(signal_row(label, field, episodes, stats, failure_goal))
        for name, encoder, dim, overrides in refit_specs(model, args) if args.refit else ():
            start = time.perf_counter()
            field = refit(model, encoder, dim, args.refit, **overrides)
            label = f"new field on {name}, {args.refit} updates ({time.perf_counter() - start:.0f} s)"
            scoring_encoder = None if name.startswith("policy features") else encoder
            lines.append(signal_row(label, field, episodes, stats, "prototype", scoring_encoder))
    command = (
        f"python benchmarks/bench_progress_signal.py --variant {args.variant} --iterations {args.iterations} "
        f"--extra-updates {' '.join(map(str, args.extra_updates))}" + (f" --refit {args.refit}" if args.refit else "")
    )
    if args.refit_failure_targets:
        command += f" --refit-failure-targets {' '.join(args.refit_failure_targets)}"
    if args.output != "progress_signal.md":
        command += f" --output {args.output}"
    body = f"""
`{command}`

The final PF-GRPO policy and field of each task of the online-guards pilot variant `{args.variant}`
(`benchmarks/online-guards/{args.variant}/runs`), {args.iterations} fresh iterations of 4 groups x 8
rollouts each (reset seeds the run never used). `A_prog` as PF-GRPO adds it (raw, per chunk); the
correlations are Spearman's, averaged over rollouts: of `V_bar(o_{{t+1}}, goal)` with the dense reward
of chunk `t` (levels), and of their chunk-to-chunk changes (what each chunk's `A_prog` says against
what the env's own shaping says of that chunk); "failure ranking" ranks each group's failures by
their final value and final reward. Own-terminal error: `|V_bar(o_t, o_T) + (T - t)|`, the step
calibration of eq. pf_step on the rollouts' own terminals. "+ N updates": the field trained N more
steps on its buffer with these rollouts added. "new field on ...": a field of the run's configuration
(another seed) trained from scratch on the run's whole buffer (demos and every rollout of the run),
reading the final policy's features or the raw observations standardised by the buffer's mean and std.

{chr(10).join(lines)}
"""
    write_report(args.output, "Progress signal: what A_prog says about each chunk", body)


if __name__ == "__main__":
    main()
