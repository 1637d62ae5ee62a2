"""Held-out MT10 tasks (issue #19): does a Progress Field trained on the other tasks guide adaptation to a new one?

    python benchmarks/bench_heldout.py [--tasks reach-v3 ...] [--seeds 3] [--steps 160000] [--report-only]

The paper's transfer experiment (its Fig. 4b-c) on ``pfrl_gym/MetaWorld-MT10-v3``. Per seed, one
SFT start for everything: BC on MT10's 100 suite demos (10 per task, noise 0.3, the zoo's MT10
BC config) trained on all ten tasks, so every arm adapts the same policy. Then, for each held-out
task in turn, online adaptation on that task alone (``env_kwargs: {start_tasks: [task]}``: its
50 variations, MT10's spaces, so the MT10 policy loads unchanged), one run per arm:

- ``grpo``: GRPO (no field);
- ``pf_grpo_heldout``: PF-GRPO whose field warms up on the other nine tasks' demos only
  (``field_holdout_tasks: [task]``); the held-out task's prototype is set from its first
  successful rollouts, and the field keeps training online on them;
- ``pf_grpo_scalar_heldout``: the same with the paper's direct scalar head (``head: scalar``);
- ``pf_grpo_all``: PF-GRPO whose field warms up on all ten tasks' demos (the upper reference).

All PF-GRPO arms use the zoo's MT10 PF-GRPO config (its field_kwargs, failure_targets none);
GRPO the zoo's MT10 GRPO config; both with 4 groups of 8 per iteration (the single-task Meta-World
entries' groups: MT10's 10 groups are one per task). Before adaptation, the VOC (Spearman of ``V(o_t, o_T)`` with
``t``, goal = the trajectory's own terminal, since a held-out task has no prototype yet) of each
head after its warm-up is measured on 10 noise-free expert episodes of the held-out task and on
the failed rollouts of 16 BC rollouts of it. Runs resume (one ``result.json`` per run under
``benchmarks/mt10-heldout/runs``). Writes ``benchmarks/mt10-heldout/results.md``.

Default held-out tasks: the four MT10 tasks whose BC start leaves room (0.34-0.58 in
benchmarks/imitation.md: peg-insert-side, pick-place, push, reach) and door-open-v3 (BC 1.00:
it measures only whether adaptation keeps a finished task), five as the issue asks.
"""

from __future__ import annotations

import argparse
import json
import os
import sys
import time
from pathlib import Path

import numpy as np
from _report import BENCHMARK_DIR, write_report

MT10 = "pfrl_gym/MetaWorld-MT10-v3"
TASKS = ("peg-insert-side-v3", "pick-place-v3", "push-v3", "reach-v3", "door-open-v3")
ARMS = ("grpo", "pf_grpo_heldout", "pf_grpo_scalar_heldout", "pf_grpo_all")
LABELS = {
    "bc": "BC start (all 10 tasks)",
    "grpo": "GRPO",
    "pf_grpo_heldout": "PF-GRPO, field on the other 9",
    "pf_grpo_scalar_heldout": "PF-GRPO, scalar head on the other 9",
    "pf_grpo_all": "PF-GRPO, field on all 10 (reference)",
}
OUT = Path(os.environ.get("PFRL_HELDOUT_OUT", BENCHMARK_DIR / "mt10-heldout"))
RUNS = OUT / "runs"
DEMOS, DEMO_NOISE, DEMO_SEED = 100, 0.3, 1000
GROUPS = 4  # groups per iteration on one task, as the single-task Meta-World configs (MT10's 10 are one per task)
EXPERT_SEED = 5000  # held-out expert episodes for the VOC (demos use 1000.., evaluation 0..49)


def arm_hyperparams(arm: str, task: str) -> dict:
    """The zoo config overrides of an arm for held-out ``task``."""
    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.config import resolve_config

    params: dict = {"n_groups": GROUPS}
    if arm == "grpo":
        return params
    field_kwargs = dict(resolve_config(get_algo("pf_grpo"), MT10).hyperparams.get("field_kwargs") or {})
    if arm != "pf_grpo_all":
        params["field_holdout_tasks"] = [task]
    if arm == "pf_grpo_scalar_heldout":
        params["field_kwargs"] = {**field_kwargs, "head": "scalar"}
    return params


def resolved_hyperparams(algo: str, arm: str, task: str) -> dict:
    """The constructor arguments a run of ``arm`` gets now: the zoo's MT10 entry with the arm's overrides."""
    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.config import resolve_config

    return _as_json(resolve_config(get_algo(algo), MT10, None, arm_hyperparams(arm, task)).hyperparams)


def recorded_hyperparams(record: dict) -> dict | None:
    """The settings a finished run was made with: its record's, else its run folder's config.yml (older records)."""
    from pfrl_gym.zoo.errors import ZooError
    from pfrl_gym.zoo.runs import Run

    if "hyperparams" in record:
        return record["hyperparams"]
    try:
        return _as_json(Run.load(record["run_path"]).config.hyperparams)
    except ZooError:  # the run folder is gone (a fresh checkout holds only the record)
        return None


def _as_json(value: dict) -> dict:
    """``value`` as a JSON record holds it (tuples as lists), so a record and a fresh config compare equal."""
    return json.loads(json.dumps(value))


def record_path(task: str, arm: str, seed: int) -> Path:
    return RUNS / task / arm / f"seed{seed}" / "result.json"


def demos_path() -> Path:
    from pfrl_gym.data.demos import collect_demos

    path = RUNS / "demos"
    if not path.exists():  # the mt10 suite's demonstrations: seeds 1000..1099 cycle through the tasks
        collect_demos(MT10, DEMOS, noise=DEMO_NOISE, seed=DEMO_SEED, path=path.resolve())
    return path


def train_bc(seed: int, steps: int = -1, eval_episodes: int | None = None) -> dict:
    """The seed's SFT start on all ten tasks (cached)."""
    from pfrl_gym.zoo.evaluation import EVALUATE_AT_END_ONLY, read_success_curve
    from pfrl_gym.zoo.runs import TrainOptions
    from pfrl_gym.zoo.train import train

    path = record_path("all", "bc", seed)
    if path.is_file():
        record = json.loads(path.read_text())
        if Path(record["model_path"]).is_file():
            return record  # else a fresh checkout: the committed record without its model, so train it again
    started = time.perf_counter()
    options = TrainOptions(
        algo="bc",
        env_id=MT10,
        n_timesteps=steps,
        eval_episodes=eval_episodes,
        log_folder=str(path.parent / "logs"),
        seed=seed,
        eval_freq=EVALUATE_AT_END_ONLY,
        dataset=str(demos_path().resolve()),
    )
    result = train(options)
    curve = read_success_curve(result.run.path)
    record = {
        "arm": "bc",
        "seed": seed,
        "run_path": str(result.run.path.resolve()),
        "model_path": str(result.run.model_path.resolve()),
        "success": curve.success[-1],
        "task_success": curve.task_success,
        "wall_seconds": time.perf_counter() - started,
    }
    path.write_text(json.dumps(record, indent=1))
    return record


def train_online(
    task: str, arm: str, seed: int, bc: dict, steps: int, curve_points: int, eval_episodes: int | None = None
) -> dict:
    """One held-out adaptation run (cached)."""
    from pfrl_gym.zoo.evaluation import read_success_curve
    from pfrl_gym.zoo.runs import TrainOptions
    from pfrl_gym.zoo.train import train

    path = record_path(task, arm, seed)
    algo = "grpo" if arm == "grpo" else "pf_grpo"
    config = resolved_hyperparams(algo, arm, task)
    if path.is_file():
        record = json.loads(path.read_text())
        recorded = recorded_hyperparams(record)
        if recorded is None:  # an older record on a fresh checkout: nothing to compare, so it is kept
            folder = "is gone" if not Path(record["run_path"]).exists() else "holds no readable config"
            print(f"{task} {arm} seed {seed}: the record holds no settings and its run folder {folder}; kept as is")
            return record
        if recorded == config:
            if "hyperparams" not in record:  # read from its run folder: keep them with the record
                record["hyperparams"] = recorded
                path.write_text(json.dumps(record, indent=1))
            return record
        stale = path.parent.with_name(f"{path.parent.name}.stale-{time.strftime('%Y%m%d-%H%M%S')}")
        path.parent.rename(stale)  # kept, not deleted: made with other settings than the zoo's current ones
        record["run_path"] = record["run_path"].replace(str(path.parent.resolve()), str(stale.resolve()), 1)
        (stale / path.name).write_text(json.dumps(record, indent=1))
        print(f"{task} {arm} seed {seed}: the record's settings differ from the current zoo config; moved to {stale}")
    started = time.perf_counter()
    options = TrainOptions(
        algo=algo,
        env_id=MT10,
        n_timesteps=steps,
        log_folder=str(path.parent / "logs"),
        seed=seed,
        eval_freq=max(1, steps // curve_points),
        eval_episodes=eval_episodes,
        hyperparams=arm_hyperparams(arm, task),
        env_kwargs={"start_tasks": [task]},
        pretrained=bc["run_path"],
    )
    result = train(options)
    curve = read_success_curve(result.run.path)
    start = bc["task_success"].get(task)
    record = {
        "task": task,
        "arm": arm,
        "seed": seed,
        "hyperparams": config,
        "run_path": str(result.run.path.resolve()),
        "success": curve.success[-1],
        "curve": {"steps": [0, *curve.steps], "success": [start, *curve.success]},
        "wall_seconds": time.perf_counter() - started,
    }
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1))
    return record


def voc_before_adaptation(task: str, seed: int, bc: dict) -> dict:
    """VOC of each head after its warm-up, on the held-out task's expert episodes and BC failures (cached)."""
    from pfrl_gym.algos.common import as_policy_trajectory
    from pfrl_gym.algos.pf_grpo import PFGRPO
    from pfrl_gym.data import Trajectory, collect_demos, load_demos
    from pfrl_gym.data.trajectory import decision_rows
    from pfrl_gym.progress import value_order_correlation
    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.config import resolve_config

    path = record_path(task, "voc", seed)
    if path.is_file():
        return json.loads(path.read_text())
    experts_path = RUNS / task / "experts"
    if not experts_path.exists():
        collect_demos(MT10, 10, 0.0, EXPERT_SEED, path=experts_path.resolve(), env_kwargs={"start_tasks": [task]})
    experts = load_demos(experts_path)
    result: dict = {"task": task, "seed": seed}
    rollouts = None
    for arm in ("pf_grpo_heldout", "pf_grpo_scalar_heldout", "pf_grpo_all"):
        config = resolve_config(get_algo("pf_grpo"), MT10, overrides=arm_hyperparams(arm, task)).hyperparams
        params = {key: value for key, value in config.items() if key not in ("policy", "policy_kwargs")}
        params["n_groups"] = 2  # 16 BC rollouts for the failures
        model = PFGRPO.from_pretrained(bc["model_path"], MT10, env_kwargs={"start_tasks": [task]}, seed=seed, **params)
        model.warm_up_field(model.field_warmup_updates, model.pf_batch_size, model._encoder())
        field, encoder = model.progress_field, model._encoder()
        flat = [as_policy_trajectory(t, model.observation_space) for t in experts]
        expert_rows = [
            Trajectory(t.observations[decision_rows(len(t.observations), model.chunk_size)], True, task) for t in flat
        ]
        if rollouts is None:  # the same BC rollouts for every head
            rollouts, _ = model.group_env.collect_episodes(model._act, 0, terminal_features=True)
        failures = [Trajectory(e.features, True, task) for e in rollouts if not e.success]
        vocs = {
            "experts": [value_order_correlation(v) for v in field.trajectory_values(expert_rows, encoder)],
            "failures": [value_order_correlation(v) for v in field.trajectory_values(failures)] if failures else [],
        }
        result[arm] = {k: float(np.mean(v)) if v else None for k, v in vocs.items()}
        result[arm]["n_failures"] = len(failures)
        model.group_env.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(result, indent=1))
    return result


def _cell(values: list[float]) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "–"
    return f"{np.mean(values):.2f} ± {np.std(values):.2f} (n={len(values)})"


def report(tasks: list[str], seeds: int, command: str) -> None:
    def load(task: str, arm: str) -> list[dict]:
        paths = [record_path(task, arm, s) for s in range(seeds)]
        return [json.loads(p.read_text()) for p in paths if p.is_file()]

    bcs = load("all", "bc")
    lines = [
        "| held-out task | " + " | ".join(LABELS[a] for a in ("bc", *ARMS)) + " |",
        "|---|" + "---:|" * (1 + len(ARMS)),
    ]
    means: dict[str, list[float]] = {arm: [] for arm in ("bc", *ARMS)}
    for task in tasks:
        cells = [_cell([b["task_success"].get(task) for b in bcs])]
        means["bc"] += [b["task_success"].get(task) for b in bcs]
        for arm in ARMS:
            finals = [r["success"] for r in load(task, arm)]
            means[arm] += finals
            cells.append(_cell(finals))
        lines.append(f"| {task} | " + " | ".join(cells) + " |")
    lines.append("| mean of the runs | " + " | ".join(_cell(means[a]) for a in ("bc", *ARMS)) + " |")
    curves = ["| held-out task | arm | seed | env steps | success |", "|---|---|---:|---|---|"]
    for task in tasks:
        for arm in ARMS:
            for r in load(task, arm):
                steps = ", ".join(str(s) for s in r["curve"]["steps"])
                success = ", ".join("–" if s is None else f"{s:.2f}" for s in r["curve"]["success"])
                curves.append(f"| {task} | {LABELS[arm]} | {r['seed']} | {steps} | {success} |")
    voc = [
        "| held-out task | head | VOC experts | VOC BC failures (own terminal) | failures |",
        "|---|---|---:|---:|---:|",
    ]
    for task in tasks:
        for arm in ("pf_grpo_heldout", "pf_grpo_scalar_heldout", "pf_grpo_all"):
            rows = [r[arm] for r in load(task, "voc")]
            if rows:
                voc.append(
                    f"| {task} | {LABELS[arm]} | {_cell([r['experts'] for r in rows])} | "
                    f"{_cell([r['failures'] for r in rows])} | {sum(r['n_failures'] for r in rows)} |"
                )
    body = f"""
`{command}`

{__doc__.split(chr(10) + chr(10), 1)[1].strip()}

## Final success on the held-out task (its 50 variations, deterministic)

{chr(10).join(lines)}

## VOC of each head after its warm-up, before adaptation

{chr(10).join(voc)}

## Curves

{chr(10).join(curves)}
"""
    write_report(str(OUT / "results.md"), "Held-out MT10 tasks (issue #19)", body)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--tasks", nargs="+", default=list(TASKS))
    parser.add_argument("--seeds", type=int, default=3)
    parser.add_argument("--arms", nargs="+", default=list(ARMS), choices=ARMS)
    parser.add_argument("--steps", type=int, default=160_000, help="online env steps per run")
    parser.add_argument("--curve-points", type=int, default=4)
    parser.add_argument("--bc-steps", type=int, default=-1, help="BC gradient steps (default: the zoo config's)")
    parser.add_argument(
        "--eval-episodes", type=int, default=None, help="evaluation episodes (default: every start once)"
    )
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    command = "python benchmarks/bench_heldout.py " + " ".join(sys.argv[1:])
    if not args.report_only:
        import torch

        import pfrl_gym  # noqa: F401  (registers the envs)

        torch.set_num_threads(1)
        for seed in range(args.seeds):
            bc = train_bc(seed, args.bc_steps, args.eval_episodes)
            for task in args.tasks:
                voc_before_adaptation(task, seed, bc)
                for arm in args.arms:
                    train_online(task, arm, seed, bc, args.steps, args.curve_points, args.eval_episodes)
                    report(args.tasks, args.seeds, command)
    report(args.tasks, args.seeds, command)


if __name__ == "__main__":
    main()
