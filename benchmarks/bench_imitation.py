"""The SFT stage against a plain reference learner (issue #15): writes benchmarks/imitation.md.

    python benchmarks/bench_imitation.py [--jobs 2] [--groups mw10 mw50 mt10 aloha50] [--seeds 0 1 2]

Every arm learns from the same scripted-expert demonstrations (reset seeds from 1000, Gaussian
action noise, so part of them fail):

- ``bc``: ``pfrl-zoo train --algo bc`` with the zoo config's defaults (zoo_configs/bc.yml);
- ``bc_success``: the same, imitating the successful demonstrations only (``imitate_failures: false``);
- ``pf_awr``: ``pfrl-zoo train --algo pf_awr`` with its defaults (zoo_configs/pf_awr.yml): every
  demonstration imitated, weighted by ``exp(A_prog / beta)``, as eq. offline_awbc reads;
- ``pf_awr_success``: the same, imitating the successful demonstrations only (``imitate_failures:
  false``, the default before this benchmark measured it);
- ``pf_awr_beta05``: ``pf_awr`` at the paper's temperature and clip (``beta: 0.5``, ``weight_max: 20``;
  the zoo config has 1.5 and 5);
- ``bc_transformer``: ``bc`` with the transformer trunk (``policy_kwargs: {trunk: transformer}``,
  d_model 128, 2 layers; 28 times the MLP's cost per step, benchmarks/bc_speed.md);
- ``reference``: benchmarks/reference_bc.py, a 40-line MLP learner outside the library.

Each is evaluated deterministically and (the library's Gaussian policies) with sampled actions on
each Meta-World variation once (MT10: each of its 500 task variations), 50 seeded episodes on
ALOHA. Training seconds are the wall time of the training call (demo loading, model set-up and
saving included) with one torch thread. Finished runs are kept as JSON records in
benchmarks/imitation/records and reused; ``--force`` retrains them.
"""

from __future__ import annotations

import argparse
import json
import multiprocessing
import sys
import time
from collections import defaultdict
from concurrent.futures import ProcessPoolExecutor, as_completed
from dataclasses import asdict, dataclass
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import BENCHMARK_DIR, write_report  # noqa: E402

RECORDS = BENCHMARK_DIR / "imitation" / "records"
#: the analysis of the results, written by hand (appended to the report as it is)
NOTES = BENCHMARK_DIR / "imitation" / "notes.md"
CACHE = BENCHMARK_DIR / ".cache" / "imitation"
DEMO_SEED = 1000
HOLD_STEPS = 100
ARMS = (
    "bc",
    "bc_pertask",
    "bc_success",
    "pf_awr",
    "pf_awr_pertask",
    "pf_awr_success",
    "pf_awr_beta05",
    "pf_awr_fnone",
    "pf_awr_normw",
    "pf_awr_raw",
    "bc_taskinput",
    "bc_transformer",
    "reference",
)
ARM_LABELS = {
    "bc": "BC",
    "bc_pertask": "BC (per-task state statistics)",
    "pf_awr_pertask": "PF-AWR (per-task state statistics)",
    "bc_success": "BC (successes only)",
    "pf_awr": "PF-AWR",
    "pf_awr_success": "PF-AWR (successes only)",
    "pf_awr_beta05": "PF-AWR (beta 0.5, clip 20)",
    "pf_awr_fnone": "PF-AWR (failures as negatives only)",
    "pf_awr_normw": "PF-AWR (weights / batch mean)",
    "pf_awr_raw": "PF-AWR (field on raw states)",
    "bc_taskinput": "BC (per-task statistics and input layers)",
    "bc_transformer": "BC (transformer trunk)",
    "reference": "reference MLP",
}
# the zoo configs' policy with each task's states standardised by that task's statistics
PER_TASK_POLICY = {"trunk": "mlp", "mlp_hidden": [512, 512], "per_task_statistics": True}
# ... and with one first-layer weight matrix per task on top of the shared one (MT10's ten tasks)
TASK_INPUT_POLICY = {**PER_TASK_POLICY, "task_input_layers": 10}
# the library arms: (algorithm, hyperparameters over the zoo config's)
LIBRARY_ARMS: dict[str, tuple[str, dict]] = {
    "bc": ("bc", {}),
    "bc_success": ("bc", {"imitate_failures": False}),
    "pf_awr": ("pf_awr", {}),
    "pf_awr_success": ("pf_awr", {"imitate_failures": False}),
    "pf_awr_beta05": ("pf_awr", {"beta": 0.5, "weight_max": 20.0}),
    # the field trains failed demos only as contrastive negatives (PF-GRPO's Meta-World default)
    "pf_awr_fnone": ("pf_awr", {"field_kwargs": {"hidden_dim": 256, "failure_targets": "none"}}),
    # the weights divided by their batch mean: the policy's step size as BC's
    "pf_awr_normw": ("pf_awr", {"normalize_weights": True}),
    # the field reads the observations themselves, not the policy trunk that trains beside it
    "pf_awr_raw": ("pf_awr", {"features": "raw"}),
    "bc_transformer": ("bc", {"policy_kwargs": {"trunk": "transformer"}}),
    "bc_pertask": ("bc", {"policy_kwargs": PER_TASK_POLICY}),
    "pf_awr_pertask": ("pf_awr", {"policy_kwargs": PER_TASK_POLICY}),
    "bc_taskinput": ("bc", {"policy_kwargs": TASK_INPUT_POLICY}),
}
MW_DEV = ("assembly", "shelf-place", "pick-place-wall", "peg-insert-side")


def data_suffix(steps_after_success: int, relative_positions: bool) -> str:
    """``""`` for plain demos, ``"_hold<N>"`` / ``"_rel"`` for the opt-in Meta-World imitation data."""
    return (f"_hold{steps_after_success}" if steps_after_success else "") + ("_rel" if relative_positions else "")


@dataclass(frozen=True)
class Dataset:
    """One group's demonstrations of one env id."""

    group: str
    env_id: str
    demos: int
    noise: float
    eval_episodes: int | None  # None: each Meta-World variation once
    steps_after_success: int = 0  # expert steps recorded past each demo's first success
    relative_positions: bool = False  # Meta-World observations with goal/object - hand appended

    @property
    def key(self) -> str:
        suffix = data_suffix(self.steps_after_success, self.relative_positions)
        return f"{self.env_id.replace('/', '-')}_{self.demos}x{self.noise}{suffix}"

    @property
    def env_kwargs(self) -> dict:
        """``gym.make`` kwargs of the demo, training and evaluation envs."""
        return {"relative_positions": True} if self.relative_positions else {}


GROUPS: dict[str, list[Dataset]] = {
    "mw10": [Dataset("mw10", f"pfrl_gym/MetaWorld-{t}-v3", 10, 0.3, None) for t in MW_DEV],
    "mw50": [Dataset("mw50", f"pfrl_gym/MetaWorld-{t}-v3", 50, 0.3, None) for t in MW_DEV],
    "mw10hold": [Dataset("mw10hold", f"pfrl_gym/MetaWorld-{t}-v3", 10, 0.3, None, HOLD_STEPS, True) for t in MW_DEV],
    # the two changes of mw10hold one at a time
    "mw10hold_only": [
        Dataset("mw10hold_only", f"pfrl_gym/MetaWorld-{t}-v3", 10, 0.3, None, HOLD_STEPS) for t in MW_DEV
    ],
    "mw10rel_only": [
        Dataset("mw10rel_only", f"pfrl_gym/MetaWorld-{t}-v3", 10, 0.3, None, relative_positions=True) for t in MW_DEV
    ],
    "mt10": [Dataset("mt10", "pfrl_gym/MetaWorld-MT10-v3", 100, 0.3, None)],
    # the same demonstrations continued past their success, with relative positions (issue #15, reach-v3)
    "mt10hold": [Dataset("mt10hold", "pfrl_gym/MetaWorld-MT10-v3", 100, 0.3, None, HOLD_STEPS, True)],
    "aloha50": [
        Dataset("aloha50", "pfrl_gym/AlohaTransferCube-v0", 50, 0.3, 50),
        # insertion's expert fails every time from noise 0.2 on (zoo_configs/benchmarks.yml, aloha suite)
        Dataset("aloha50", "pfrl_gym/AlohaInsertion-v0", 50, 0.14, 50),
    ],
}
GROUP_TITLES = {
    "mw10": "Meta-World mw-dev tasks, 10 demonstrations (noise 0.3)",
    "mw50": "Meta-World mw-dev tasks, 50 demonstrations (noise 0.3)",
    "mw10hold": f"Meta-World mw-dev tasks, the same 10 demonstrations continued {HOLD_STEPS} steps past their "
    "success, observations with relative positions",
    "mw10hold_only": f"Meta-World mw-dev tasks, 10 demonstrations continued {HOLD_STEPS} steps past their success",
    "mw10rel_only": "Meta-World mw-dev tasks, 10 demonstrations, observations with relative positions",
    "mt10": "Meta-World MT10, one policy, 100 demonstrations (10 per task, noise 0.3)",
    "mt10hold": f"Meta-World MT10, the same 100 demonstrations continued {HOLD_STEPS} steps past their "
    "success, observations with relative positions",
    "aloha50": "ALOHA bimanual, 50 demonstrations (transfer-cube noise 0.3, insertion 0.14)",
}


def record_path(dataset: Dataset, arm: str, seed: int) -> Path:
    return RECORDS / dataset.group / dataset.key / f"{arm}_seed{seed}.json"


def run_root(dataset: Dataset, arm: str) -> Path:
    """The log folder of one arm's ``pfrl-zoo`` runs on ``dataset`` (``<root>/<algo>/<Env>_<k>``)."""
    return CACHE / "runs" / dataset.group / dataset.key / arm


def finished_runs(dataset: Dataset, arm: str) -> list[Path]:
    """The arm's run folders with a final model, the latest one of each seed, in seed order."""
    from pfrl_gym.zoo.runs import Run

    latest: dict[int, Path] = {}
    root = run_root(dataset, arm) / LIBRARY_ARMS[arm][0]
    for path in sorted(root.glob("*_*"), key=lambda p: int(p.name.rsplit("_", 1)[1])):
        run = Run.load(path)
        if run.model_path.is_file():
            latest[run.options.seed] = path
    return [latest[seed] for seed in sorted(latest)]


def demo_path(dataset: Dataset) -> Path:
    return CACHE / "demos" / dataset.key


def collect(dataset: Dataset) -> str:
    """The group's demonstrations (collected once into the cache)."""
    from pfrl_gym.data import collect_demos

    path = demo_path(dataset)
    if not (path / "data").exists():
        collect_demos(
            dataset.env_id,
            dataset.demos,
            dataset.noise,
            seed=DEMO_SEED,
            path=path,
            env_kwargs=dataset.env_kwargs,
            steps_after_success=dataset.steps_after_success,
            overwrite=True,
        )
    return str(path)


def _success_by_task(result) -> dict[str, float]:
    return result.task_success_rates() if result.tasks is not None else {}


def run_library_arm(dataset: Dataset, arm: str, seed: int) -> dict:
    """Train one pfrl-zoo run and evaluate it deterministically and sampled."""
    import torch as th

    from pfrl_gym.zoo.envs import evaluation_seeds
    from pfrl_gym.zoo.evaluation import evaluate
    from pfrl_gym.zoo.runs import TrainOptions
    from pfrl_gym.zoo.train import env_setup, train

    th.set_num_threads(1)
    algo, hyperparams = LIBRARY_ARMS[arm]
    if dataset.env_kwargs:
        hyperparams = {**hyperparams, "env_kwargs": dataset.env_kwargs}
    options = TrainOptions(
        algo=algo,
        env_id=dataset.env_id,
        log_folder=str(run_root(dataset, arm)),
        seed=seed,
        eval_freq=-1,
        hyperparams=hyperparams,
        dataset=demo_path(dataset).as_posix(),
        progress=False,
        verbose=0,
    )
    start = time.perf_counter()
    result = train(options)
    seconds = time.perf_counter() - start
    from pfrl_gym.zoo.algos import get_algo

    env = env_setup(get_algo(algo), dataset.env_id, result.run.config).make()
    seeds = evaluation_seeds(env, dataset.eval_episodes)
    deterministic = evaluate(result.model, env, seeds, deterministic=True)
    sampled = evaluate(result.model, env, seeds, deterministic=False)
    env.close()
    std = result.model.policy.action_std()
    return {
        "deterministic": deterministic.success_rate,
        "sampled": sampled.success_rate,
        "deterministic_per_task": _success_by_task(deterministic),
        "sampled_per_task": _success_by_task(sampled),
        "train_seconds": seconds,
        "gradient_steps": int(result.model.num_timesteps),
        "action_std": None if std is None else float(std.mean()),
        "episodes": len(seeds),
        "hyperparams": hyperparams,
    }


def run_reference_arm(dataset: Dataset, seed: int) -> dict:
    import gymnasium as gym
    import torch as th
    from reference_bc import evaluate_reference, train_reference

    from pfrl_gym.data import load_demos
    from pfrl_gym.zoo.envs import evaluation_seeds

    th.set_num_threads(1)
    start = time.perf_counter()
    policy = train_reference(load_demos(demo_path(dataset)), chunk_size=5, steps=5000, seed=seed)
    seconds = time.perf_counter() - start
    probe = gym.make(dataset.env_id, **dataset.env_kwargs)
    seeds = evaluation_seeds(probe, dataset.eval_episodes)
    probe.close()
    success, tasks = evaluate_reference(policy, dataset.env_id, seeds, dataset.env_kwargs)
    per_task = {}
    if len(set(tasks)) > 1:
        per_task = {task: float(np.mean(success[np.asarray(tasks) == task])) for task in sorted(set(tasks))}
    return {
        "deterministic": float(success.mean()),
        "sampled": None,
        "deterministic_per_task": per_task,
        "sampled_per_task": {},
        "train_seconds": seconds,
        "gradient_steps": 5000,
        "action_std": None,
        "episodes": len(seeds),
    }


def run_one(dataset: Dataset, arm: str, seed: int, commit: str) -> Path:
    """One run and its record; ``commit``: the code the workers imported (read once, when the suite starts)."""
    collect(dataset)
    record = run_reference_arm(dataset, seed) if arm == "reference" else run_library_arm(dataset, arm, seed)
    record.update({"dataset": asdict(dataset), "arm": arm, "seed": seed, "commit": commit})
    path = record_path(dataset, arm, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    path.write_text(json.dumps(record, indent=1))
    return path


# ------------------------------------------------------------------------------------------ report


def _load(group: str) -> dict[tuple[str, str], list[dict]]:
    records: dict[tuple[str, str], list[dict]] = defaultdict(list)
    for path in sorted((RECORDS / group).glob("*/*.json")):
        record = json.loads(path.read_text())
        records[(record["dataset"]["env_id"], record["arm"])].append(record)
    return records


def _cell(values: list[float | None]) -> str:
    values = [v for v in values if v is not None]
    if not values:
        return "—"
    return f"{np.mean(values):.2f} ± {np.std(values):.2f}" if len(values) > 1 else f"{values[0]:.2f}"


def _short(env_id: str) -> str:
    return env_id.split("/")[-1].removeprefix("MetaWorld-").removesuffix("-v3").removesuffix("-v0")


def _group_arms(records: dict[tuple[str, str], list[dict]]) -> list[str]:
    """The arms with at least one record in a group, in ``ARMS`` order."""
    return [arm for arm in ARMS if any(key[1] == arm for key in records)]


def group_table(group: str) -> str:
    records = _load(group)
    if not records:
        return ""
    arms = _group_arms(records)
    envs = [d.env_id for d in GROUPS[group] if any((d.env_id, arm) in records for arm in arms)]
    lines = [
        f"### {GROUP_TITLES[group]}",
        "",
        "Success, mean ± std over seeds (n = seeds): deterministic / sampled; training seconds.",
        "",
        "| task | " + " | ".join(ARM_LABELS[a] for a in arms) + " |",
        "|---|" + "---|" * len(arms),
    ]
    means: dict[str, list[float]] = defaultdict(list)
    for env_id in envs:
        cells = []
        for arm in arms:
            runs = records.get((env_id, arm), [])
            if not runs:
                cells.append("—")
                continue
            det = [r["deterministic"] for r in runs]
            means[arm].append(float(np.mean(det)))
            sampled = "" if runs[0]["sampled"] is None else f" / {_cell([r['sampled'] for r in runs])}"
            seconds = np.mean([r["train_seconds"] for r in runs])
            cells.append(f"**{_cell(det)}**{sampled} (n={len(runs)}; {seconds:.0f} s)")
        lines.append(f"| {_short(env_id)} | " + " | ".join(cells) + " |")
    if len(envs) > 1:  # a mean over every task, or none (a partial mean would not compare)
        cells = [f"**{np.mean(means[a]):.2f}**" if len(means[a]) == len(envs) else "—" for a in arms]
        lines.append("| **mean** | " + " | ".join(cells) + " |")
    per_task = _per_task_table(records, envs, arms)
    return "\n".join(lines) + ("\n\n" + per_task if per_task else "")


def _per_task_table(records: dict[tuple[str, str], list[dict]], envs: list[str], arms: list[str]) -> str:
    """Deterministic success per task of a multi-task env."""
    rows = []
    for env_id in envs:
        tasks = sorted({t for arm in arms for r in records.get((env_id, arm), []) for t in r["deterministic_per_task"]})
        if not tasks:
            continue
        rows += [f"Per task ({_short(env_id)}, deterministic, mean over seeds):", ""]
        rows += ["| task | " + " | ".join(ARM_LABELS[a] for a in arms) + " |", "|---|" + "---|" * len(arms)]
        for task in tasks:
            cells = []
            for arm in arms:
                values = [r["deterministic_per_task"].get(task) for r in records.get((env_id, arm), [])]
                cells.append(_cell(values))
            rows.append(f"| {task} | " + " | ".join(cells) + " |")
    return "\n".join(rows)


def _mean(group: str, env_id: str, arm: str, key: str = "deterministic", task: str | None = None) -> float | None:
    runs = _load(group).get((env_id, arm), [])
    values = [r[f"{key}_per_task"].get(task) if task else r[key] for r in runs]
    values = [v for v in values if v is not None]
    return float(np.mean(values)) if values else None


def _verdict(value: float | None, bar: float | None, text: str) -> str:
    if value is None or bar is None:
        return f"- {text}: not measured"
    return f"- {text}: {value:.3f} vs {bar:.3f}: {'met' if value >= bar - 1e-9 else 'NOT met'}"


def goals() -> str:
    """The goals of issue #15, checked against the records (deterministic success, mean over seeds)."""
    lines = ["### Goals of issue #15", ""]
    for group in ("mw10", "mw10hold"):
        for dataset in GROUPS[group]:
            bc, reference = _mean(group, dataset.env_id, "bc"), _mean(group, dataset.env_id, "reference")
            lines.append(_verdict(bc, reference, f"BC >= reference, {_short(dataset.env_id)} ({group})"))
    mt10 = GROUPS["mt10"][0].env_id
    for group, label in (("mt10", "MT10"), ("mt10hold", f"MT10 (demos held {HOLD_STEPS} steps, relative positions)")):
        for arm in ("bc", "bc_pertask", "bc_taskinput"):
            name = ARM_LABELS[arm]
            lines.append(_verdict(_mean(group, mt10, arm), 0.80, f"{label} {name} >= 0.80"))
            lines.append(_verdict(_mean(group, mt10, arm, task="reach-v3"), 0.90, f"{label} {name} reach-v3 >= 0.90"))
    transfer, insertion = (d.env_id for d in GROUPS["aloha50"])
    lines.append(_verdict(_mean("aloha50", transfer, "bc"), 0.50, "ALOHA transfer-cube BC >= 0.50"))
    lines.append(_verdict(_mean("aloha50", insertion, "bc"), 0.20, "ALOHA insertion BC >= 0.20"))
    for group in ("mw10", "mw50", "mw10hold", "aloha50", "mt10", "mt10hold"):
        for dataset in GROUPS[group]:
            awr, bc = _mean(group, dataset.env_id, "pf_awr"), _mean(group, dataset.env_id, "bc")
            lines.append(_verdict(awr, bc, f"PF-AWR >= BC, {_short(dataset.env_id)} ({group})"))
    return "\n".join(lines)


def write(groups: list[str], seeds: list[int], jobs: int) -> None:
    tables = [table for group in GROUPS if (table := group_table(group))]
    body = __doc__.split("\n\n", 2)[2].strip() + "\n\n" + goals() + "\n\n" + "\n\n".join(tables)
    body += f"\n\nThis run: groups {' '.join(groups)}, seeds {' '.join(map(str, seeds))}, {jobs} runs at a time."
    if NOTES.is_file():
        body += "\n\n## What the numbers say (written by hand, benchmarks/imitation/notes.md)\n\n" + NOTES.read_text()
    write_report("imitation.md", "Imitation (SFT): the library's BC and PF-AWR against a plain reference learner", body)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--jobs", type=int, default=2)
    parser.add_argument("--groups", nargs="+", default=list(GROUPS), choices=list(GROUPS))
    parser.add_argument("--seeds", nargs="+", type=int, default=[0, 1, 2])
    parser.add_argument("--arms", nargs="+", default=list(ARMS), choices=list(ARMS))
    parser.add_argument("--tasks", nargs="+", default=None, help="only these tasks of the groups (e.g. assembly)")
    parser.add_argument("--force", action="store_true", help="retrain runs that have a record")
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    if not args.report_only:
        from pfrl_gym.zoo.provenance import git_commit

        commit = git_commit(BENCHMARK_DIR)
        datasets = [d for g in args.groups for d in GROUPS[g] if args.tasks is None or _short(d.env_id) in args.tasks]
        context = multiprocessing.get_context("spawn")
        with ProcessPoolExecutor(args.jobs, mp_context=context) as pool:
            for future in as_completed([pool.submit(collect, d) for d in datasets]):
                print("demos:", future.result(), flush=True)
            todo = [
                (d, arm, seed)
                for d in datasets
                for seed in args.seeds
                for arm in args.arms
                if args.force or not record_path(d, arm, seed).exists()
            ]
            futures = {pool.submit(run_one, *job, commit): job for job in todo}
            for future in as_completed(futures):
                dataset, arm, seed = futures[future]
                try:
                    print("done:", future.result(), flush=True)
                except Exception as error:  # a failed run is reported, the others go on
                    print(f"FAILED {dataset.key} {arm} seed {seed}: {error!r}", flush=True)
    write(args.groups, args.seeds, args.jobs)


if __name__ == "__main__":
    main()
