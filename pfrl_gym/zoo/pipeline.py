"""``pfrl-zoo pipeline``: the paper's recipe in one command, with the success rate after each stage.

1. collect scripted-expert demonstrations (``<log folder>/pipeline/<EnvName>_<k>/demos``);
2. PF-AWR on them (offline; ``logs/pf_awr/...``): the policy online training starts from,
   evaluated deterministically and, since GRPO learns from sampled rollouts, also sampled;
3. PF-GRPO from that run (online; ``logs/pf_grpo/...``), evaluated deterministically.

Each stage is an ordinary run of ``pfrl-zoo train`` with the algorithm's config for the env,
so every stage can be inspected, plotted, enjoyed or resumed on its own. The summary is
printed and written to ``summary.yml`` in the pipeline folder.
"""

from __future__ import annotations

import time
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import yaml
from huggingface_sb3 import EnvironmentName
from rl_zoo3.utils import get_latest_run_id

from pfrl_gym.data.demos import dataset_summary
from pfrl_gym.zoo.algos import get_algo
from pfrl_gym.zoo.collect import collect
from pfrl_gym.zoo.config import resolve_config
from pfrl_gym.zoo.envs import check_env_id, evaluation_seeds
from pfrl_gym.zoo.evaluation import EVALUATE_AT_END_ONLY, EvalResult, evaluate
from pfrl_gym.zoo.runs import TrainOptions
from pfrl_gym.zoo.train import TrainResult, env_setup, train

__all__ = ["PipelineOptions", "StageResult", "run_pipeline"]


@dataclass
class PipelineOptions:
    """The flags of ``pfrl-zoo pipeline`` (defaults from the algorithms' configs for the env)."""

    env_id: str
    log_folder: str = "logs"
    seed: int = 0
    demos: int | None = None
    demo_noise: float | None = None
    awr_timesteps: int = -1
    grpo_timesteps: int = -1
    eval_episodes: int | None = None
    online_algo: str = "pf_grpo"
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    progress: bool | None = None
    device: str = "auto"
    verbose: int = 0


@dataclass
class StageResult:
    """One line of the summary."""

    stage: str
    success_rate: float
    successes: int
    episodes: int
    path: str
    seconds: float


def _pipeline_dir(options: PipelineOptions) -> Path:
    root = Path(options.log_folder) / "pipeline"
    env_name = EnvironmentName(options.env_id)
    path = root / f"{env_name}_{get_latest_run_id(str(root), env_name) + 1}"
    path.mkdir(parents=True)
    return path


def _stage(name: str, result: EvalResult, path: Path | str, started: float) -> StageResult:
    stage = StageResult(
        name, result.success_rate, int(result.successes.sum()), len(result.successes), str(path), time.time() - started
    )
    print(
        f"    {name}: success rate {stage.success_rate:.2f} ({stage.successes}/{stage.episodes}) "
        f"[{stage.seconds:.0f} s]",
        flush=True,
    )
    return stage


def _train_stage(options: PipelineOptions, algo: str, n_timesteps: int, **extra: Any) -> TrainResult:
    return train(
        TrainOptions(
            algo=algo,
            env_id=options.env_id,
            n_timesteps=n_timesteps,
            log_folder=options.log_folder,
            seed=options.seed,
            eval_freq=EVALUATE_AT_END_ONLY,
            eval_episodes=options.eval_episodes,
            env_kwargs=dict(options.env_kwargs),
            progress=options.progress,
            device=options.device,
            verbose=options.verbose,
            **extra,
        )
    )


def _sampled_success(result: TrainResult, options: PipelineOptions) -> EvalResult:
    """Success of the policy's samples: what the online stage's rollouts start from."""
    spec = get_algo(result.run.options.algo)
    env = env_setup(spec, options.env_id, result.run.config).make()
    outcome = evaluate(result.model, env, evaluation_seeds(env, options.eval_episodes), deterministic=False)
    env.close()
    return outcome


def run_pipeline(options: PipelineOptions) -> list[StageResult]:
    """Demos, PF-AWR, then PF-GRPO (or GRPO), printing and returning the success after each stage."""
    check_env_id(options.env_id)
    get_algo(options.online_algo)
    awr_config = resolve_config(get_algo("pf_awr"), options.env_id, env_kwargs=options.env_kwargs)
    n_demos = options.demos if options.demos is not None else awr_config.n_demos or 100
    noise = options.demo_noise if options.demo_noise is not None else awr_config.demo_noise
    folder = _pipeline_dir(options)
    print(f"PF-RL pipeline on {options.env_id} -> {folder}", flush=True)
    stages: list[StageResult] = []

    started = time.time()
    print(f"[1/3] collecting {n_demos} scripted-expert demos (action noise {noise:g})", flush=True)
    demos = collect(
        options.env_id,
        n_demos,
        noise,
        options.seed,
        path=str(folder / "demos"),
        env_kwargs=awr_config.env_kwargs,
        steps_after_success=awr_config.demo_steps_after_success,
    )
    summary = dataset_summary(demos)
    stages.append(
        StageResult(
            "expert demos",
            summary["success_rate"],
            summary["successes"],
            summary["episodes"],
            str(demos),
            time.time() - started,
        )
    )

    started = time.time()
    print("[2/3] PF-AWR (offline, on the demos)", flush=True)
    offline = _train_stage(options, "pf_awr", options.awr_timesteps, dataset=str(demos))
    stages.append(_stage("PF-AWR", offline.last_eval, offline.run.path, started))
    started = time.time()
    stages.append(_stage("PF-AWR sampled", _sampled_success(offline, options), offline.run.path, started))

    started = time.time()
    online_name = {"pf_grpo": "PF-GRPO", "grpo": "GRPO"}[options.online_algo]
    print(f"[3/3] {online_name} (online, from the PF-AWR run)", flush=True)
    online = _train_stage(options, options.online_algo, options.grpo_timesteps, pretrained=str(offline.run.path))
    stages.append(_stage(online_name, online.last_eval, online.run.path, started))

    _print_summary(options, stages, folder)
    return stages


def _print_summary(options: PipelineOptions, stages: list[StageResult], folder: Path) -> None:
    (folder / "summary.yml").write_text(
        yaml.safe_dump({"options": asdict(options), "stages": [asdict(stage) for stage in stages]}, sort_keys=False)
    )
    width = max(len(stage.stage) for stage in stages)
    print(
        f"\nsuccess rates on {options.env_id} (deterministic unless marked; {stages[-1].episodes} evaluation episodes):"
    )
    for stage in stages:
        print(
            f"  {stage.stage:<{width}}  {stage.success_rate:5.2f}  ({stage.successes}/{stage.episodes})  {stage.path}"
        )
    before = next(stage for stage in stages if stage.stage == "PF-AWR")
    print(f"success before online training {before.success_rate:.2f}, after {stages[-1].success_rate:.2f}")
    print(f"summary: {folder / 'summary.yml'}", flush=True)
