"""Measurements behind the values in ``zoo_configs/``: short ``pfrl-zoo`` runs and their success rates.

Every row is one ``pfrl-zoo train`` run (in-process, :func:`pfrl_gym.zoo.train.train`) with the
algorithm's zoo config for the env plus the row's overrides, evaluated once at the end with
the CLI's protocol (each Meta-World variation once, deterministic; PointReach: 20 held-out
seeds), plus the success of sampled actions where the row asks for it. Sections can be run
one at a time; results are kept in ``benchmarks/zoo_configs.json`` and the whole report is
rewritten to ``benchmarks/zoo_configs.md`` after each section::

    python benchmarks/bench_zoo_configs.py --section field       # PF head width vs speed and success
    python benchmarks/bench_zoo_configs.py --section beta        # PF-AWR's beta / weight clip vs BC
    python benchmarks/bench_zoo_configs.py --section tasks       # PF-AWR vs BC on Meta-World tasks
    python benchmarks/bench_zoo_configs.py --section online      # PF-GRPO vs GRPO from a PF-AWR run
    python benchmarks/bench_zoo_configs.py --section pipeline    # the README's main command, timed
    python benchmarks/bench_zoo_configs.py --section sb3         # PPO / SAC on PointReach
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import tempfile
import time
from typing import Any

import torch
from _report import BENCHMARK_DIR, provenance

from pfrl_gym.zoo.algos import get_algo
from pfrl_gym.zoo.envs import evaluation_seeds
from pfrl_gym.zoo.evaluation import evaluate
from pfrl_gym.zoo.runs import TrainOptions
from pfrl_gym.zoo.train import TrainResult, env_setup, train

RESULTS = BENCHMARK_DIR / "zoo_configs.json"
REPORT = BENCHMARK_DIR / "zoo_configs.md"
END_ONLY = 10**15  # eval_freq never reached: one evaluation when training ends
POINT_REACH = "pfrl_gym/PointReach-v0"


def run(algo: str, env_id: str, n: int = -1, seed: int = 0, sampled: bool = False, **extra: Any) -> dict[str, Any]:
    """One training run in a scratch log folder; its final (and optionally sampled) success and wall time."""
    with tempfile.TemporaryDirectory() as logs:
        started = time.perf_counter()
        result: TrainResult = train(
            TrainOptions(
                algo=algo,
                env_id=env_id,
                n_timesteps=n,
                log_folder=logs,
                seed=seed,
                eval_freq=END_ONLY,
                verbose=0,
                **extra,
            )
        )
        seconds = time.perf_counter() - started
        row = {
            "algo": algo,
            "env": env_id,
            "timesteps": int(result.model.num_timesteps),
            "seed": seed,
            "overrides": extra.get("hyperparams", {}),
            "demos": extra.get("demos"),
            "success": result.last_eval.success_rate,
            "train_s": round(seconds, 1),
        }
        if sampled:
            env = env_setup(get_algo(algo), env_id, result.run.config).make()
            row["success_sampled"] = evaluate(
                result.model, env, evaluation_seeds(env), deterministic=False
            ).success_rate
        print(json.dumps(row), flush=True)
        return row


def chained(offline: dict[str, Any], online_algo: str, n_online: int, seed: int, online_params: dict) -> dict[str, Any]:
    """A PF-AWR run, then ``online_algo`` from it (both in one scratch folder)."""
    with tempfile.TemporaryDirectory() as logs:
        common = {"log_folder": logs, "seed": seed, "eval_freq": END_ONLY, "verbose": 0}
        started = time.perf_counter()
        first = train(
            TrainOptions(
                algo="pf_awr",
                env_id=offline["env"],
                n_timesteps=offline["n"],
                demos=offline["demos"],
                demo_noise=offline["noise"],
                hyperparams=offline.get("params", {}),
                **common,
            )
        )
        offline_s = time.perf_counter() - started
        env = env_setup(get_algo("pf_awr"), offline["env"], first.run.config).make()
        sampled = evaluate(first.model, env, evaluation_seeds(env), deterministic=False).success_rate
        started = time.perf_counter()
        second = train(
            TrainOptions(
                algo=online_algo,
                env_id=offline["env"],
                n_timesteps=n_online,
                pretrained=str(first.run.path),
                hyperparams=online_params,
                **common,
            )
        )
        row = {
            "env": offline["env"],
            "online_algo": online_algo,
            "seed": seed,
            "offline_success": first.last_eval.success_rate,
            "offline_sampled": sampled,
            "offline_s": round(offline_s, 1),
            "online_timesteps": int(second.model.num_timesteps),
            "online_params": online_params,
            "online_success": second.last_eval.success_rate,
            "online_s": round(time.perf_counter() - started, 1),
        }
        print(json.dumps(row), flush=True)
        return row


# ------------------------------------------------------------------------------------ sections


def section_field(args) -> list[dict]:
    """PF-AWR with the paper's 512-wide PF head vs 256 and 128 at the same step budget."""
    rows = []
    for env_id in (POINT_REACH, "pfrl_gym/MetaWorld-push-v3"):
        for hidden in (512, 256, 128):
            rows.append(
                run(
                    "pf_awr",
                    env_id,
                    n=args.steps,
                    seed=0,
                    demos=50,
                    demo_noise=0.3 if "Meta" in env_id else 1.0,
                    hyperparams={"field_kwargs": {"hidden_dim": hidden}},
                )
            )
    return rows


def section_tasks(args) -> list[dict]:
    rows = []
    for task in args.tasks:
        for algo in ("pf_awr", "bc"):
            rows.append(run(algo, f"pfrl_gym/MetaWorld-{task}", n=args.steps, seed=0, sampled=True))
    return rows


def section_beta(args) -> list[dict]:
    """PF-AWR's advantage temperature and weight clip against BC, on the first task."""
    env_id = f"pfrl_gym/MetaWorld-{args.tasks[0]}"
    rows = [run("bc", env_id, n=args.steps, seed=0)]
    for beta, weight_max in ((0.5, 20.0), (1.5, 20.0), (5.0, 20.0), (1.5, 5.0)):
        rows.append(run("pf_awr", env_id, n=args.steps, seed=0, hyperparams={"beta": beta, "weight_max": weight_max}))
    return rows


def section_online(args) -> list[dict]:
    rows = []
    offline = {"env": f"pfrl_gym/MetaWorld-{args.tasks[0]}", "n": args.steps, "demos": None, "noise": None}
    for online_algo in ("pf_grpo", "grpo"):
        rows.append(chained(offline, online_algo, args.online_steps, seed=0, online_params={}))
    return rows


def section_pipeline(args) -> list[dict]:
    env_id = f"pfrl_gym/MetaWorld-{args.tasks[0]}"
    rows = []
    for seed in args.seeds:
        with tempfile.TemporaryDirectory() as logs:
            command = ["pfrl-zoo", "pipeline", "--env", env_id, "--seed", str(seed)]
            started = time.perf_counter()
            output = subprocess.run(
                [sys.executable, "-m", "pfrl_gym.zoo.cli", *command[1:], "-f", logs],
                capture_output=True,
                text=True,
                check=True,
            ).stdout
            seconds = time.perf_counter() - started
        lines = [line.strip() for line in output.splitlines() if "success rate" in line or "before online" in line]
        rows.append({"command": " ".join(command), "wall_s": round(seconds, 1), "output": "<br>".join(lines)})
        print(json.dumps(rows[-1]), flush=True)
    return rows


def section_sb3(args) -> list[dict]:
    return [run(algo, POINT_REACH, n=n, seed=0) for algo, n in (("ppo", 100_000), ("sac", 20_000))]


SECTIONS = {
    "field": (section_field, "PF head width: speed and PF-AWR success (same step budget)"),
    "beta": (section_beta, "PF-AWR advantage temperature beta and weight clip vs BC"),
    "tasks": (section_tasks, "PF-AWR vs BC on Meta-World tasks (zoo config values)"),
    "online": (section_online, "PF-GRPO vs GRPO from the same PF-AWR run"),
    "pipeline": (section_pipeline, "`pfrl-zoo pipeline` end to end"),
    "sb3": (section_sb3, "PPO and SAC on PointReach (zoo config values)"),
}


def _table(rows: list[dict]) -> str:
    keys = list(dict.fromkeys(key for row in rows for key in row))
    lines = ["| " + " | ".join(keys) + " |", "|" + "---|" * len(keys)]
    for row in rows:
        cells = []
        for key in keys:
            value = row.get(key, "")
            cells.append(f"{value:.2f}" if isinstance(value, float) else str(value).replace("|", "/"))
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines)


def write_report(results: dict[str, Any]) -> None:
    parts = [
        "# zoo_configs: the measurements behind the values",
        "",
        "Each section is one invocation of `benchmarks/bench_zoo_configs.py` (its provenance below it). "
        "Success: the CLI's evaluation at the end of training (Meta-World: each of the 50 variations once, "
        "deterministic; PointReach: 20 held-out seeds); `success_sampled`: the same seeds with sampled actions. "
        "Wall times come from a shared 2-core machine: compare rows within a section.",
    ]
    for name, (_, title) in SECTIONS.items():
        if name in results:
            parts += ["", f"## {title}", "", results[name]["provenance"], "", _table(results[name]["rows"])]
    REPORT.write_text("\n".join(parts) + "\n")
    print(REPORT.read_text())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--section", choices=sorted(SECTIONS), required=True)
    parser.add_argument("--tasks", nargs="+", default=["push-v3"], help="Meta-World tasks (without the prefix)")
    parser.add_argument("--steps", type=int, default=-1, help="offline gradient steps (-1: the config's)")
    parser.add_argument("--online-steps", type=int, default=-1, help="online env steps (-1: the config's)")
    parser.add_argument("--seeds", type=int, nargs="+", default=[0], help="seeds of the pipeline section")
    args = parser.parse_args()
    torch.set_num_threads(1)
    results = json.loads(RESULTS.read_text()) if RESULTS.is_file() else {}
    results[args.section] = {"provenance": provenance(), "rows": SECTIONS[args.section][0](args)}
    RESULTS.write_text(json.dumps(results, indent=1))
    write_report(results)


if __name__ == "__main__":
    main()
