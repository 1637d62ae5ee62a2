"""``pfrl-zoo train``: one run of one algorithm on one env, new or resumed.

This is a thin loop of its own rather than rl-zoo's ``ExperimentManager``, because the
manager cannot do what these runs need: it gives its eval env only the command-line env
kwargs (not the config's), evaluates on SB3's unseeded resets (not each Meta-World
variation once), restarts the step count when continuing a run (``-i`` makes a new
folder and ``reset_num_timesteps=True``), has no notion of a dataset, and builds every
algorithm from a VecEnv (PF-GRPO builds its own group envs from an id). What fits is
kept: rl-zoo's flags, config format, run-folder layout and names, and its algorithm
table, into which :func:`pfrl_gym.zoo.algos.register_with_rl_zoo` adds the PF algorithms.
"""

from __future__ import annotations

import os
import sys
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from gymnasium import spaces
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, CallbackList
from stable_baselines3.common.save_util import load_from_zip_file
from stable_baselines3.common.utils import set_random_seed

from pfrl_gym.algos.progress_bar import TimestepProgressBar
from pfrl_gym.data.demos import collect_demos, dataset_summary
from pfrl_gym.zoo.algos import AlgoSpec, get_algo
from pfrl_gym.zoo.checkpoints import (
    Checkpoint,
    CheckpointCallback,
    complete_checkpoints,
    make_run_logger,
    restore_logs,
)
from pfrl_gym.zoo.config import RunConfig, model_kwargs, resolve_config
from pfrl_gym.zoo.envs import EnvSetup, check_env_id, evaluation_seeds, make_training_env
from pfrl_gym.zoo.errors import ZooError
from pfrl_gym.zoo.evaluation import EvalResult, SuccessEvalCallback, load_evaluations
from pfrl_gym.zoo.executors import failure_message
from pfrl_gym.zoo.runs import Run, TrainOptions, clear_failure_mark, marked_failed_on_error, new_run, run_lock

__all__ = ["TrainResult", "env_setup", "resume", "train"]


@dataclass
class TrainResult:
    """A finished (or interrupted) run: its folder, the trained model and its last evaluation."""

    run: Run
    model: BaseAlgorithm
    last_eval: EvalResult | None


def env_setup(spec: AlgoSpec, env_id: str, config: RunConfig) -> EnvSetup:
    """The env ``spec``'s policy acts in (chunked or raw), with the run's env kwargs."""
    if not spec.chunked:
        return EnvSetup(env_id, dict(config.env_kwargs))
    return EnvSetup(env_id, dict(config.env_kwargs), config.chunk_size, config.execute_steps, config.temporal_ensemble)


def _print(options: TrainOptions, message: str) -> None:
    if options.verbose >= 1:
        print(message, flush=True)


# ----------------------------------------------------------------------------------- datasets


@dataclass(frozen=True)
class _DemoPlan:
    """Where the run's demonstrations come from: a given dataset, or ``n_demos`` to collect into the run."""

    dataset: str | None = None
    n_demos: int = 0
    noise: float = 0.0


def _demo_plan(spec: AlgoSpec, options: TrainOptions, config: RunConfig) -> _DemoPlan | None:
    """Check ``--dataset``/``--demos`` before anything is written; ``None``: the run uses no demonstrations."""
    if not spec.takes_dataset:
        if options.dataset is not None or options.demos is not None:
            raise ZooError(f"--algo {spec.name} learns from the env only; drop --dataset/--demos")
        return None
    if options.dataset is not None:
        summary = dataset_summary(options.dataset)
        if summary["env_id"] is not None and summary["env_id"] != options.env_id:
            raise ZooError(
                f"dataset {options.dataset} was collected on {summary['env_id']}, but this run trains on "
                f"{options.env_id}; collect one with `pfrl-zoo collect --env {options.env_id}`"
            )
        return _DemoPlan(dataset=options.dataset)
    n_demos = options.demos if options.demos is not None else config.n_demos
    if n_demos is None:
        if spec.offline:
            raise ZooError(
                f"--algo {spec.name} learns from demonstrations: pass --dataset PATH or --demos N "
                "(or set n_demos: N in its config)"
            )
        return None
    noise = options.demo_noise if options.demo_noise is not None else config.demo_noise
    return _DemoPlan(n_demos=int(n_demos), noise=float(noise))


def _demos(plan: _DemoPlan, options: TrainOptions, config: RunConfig, run: Run) -> str:
    """The dataset of ``plan``, collecting it into ``<run>/demos`` first if asked to."""
    path = plan.dataset
    if path is None:
        _print(options, f"collecting {plan.n_demos} expert demos (noise {plan.noise:g}) into {run.demos_path}")
        directory = collect_demos(
            options.env_id,
            plan.n_demos,
            noise=plan.noise,
            seed=options.seed,
            path=run.demos_path.resolve(),  # minari mis-joins relative paths
            env_kwargs=config.env_kwargs,
            steps_after_success=config.demo_steps_after_success,
            overwrite=True,
        )
        path = str(directory)
    summary = dataset_summary(path)
    _print(
        options,
        f"dataset {path}: {summary['episodes']} episodes, {summary['steps']} steps, "
        f"expert success {summary['success_rate']:.2f} (noise {summary['noise']})",
    )
    return path


# --------------------------------------------------------------------------------- pretrained


def describe_space(space: spaces.Space) -> str:
    """Shapes of a space, short enough for a one-line message."""
    if isinstance(space, spaces.Dict):
        return "{" + ", ".join(f"{key}: {describe_space(sub)}" for key, sub in space.spaces.items()) + "}"
    if isinstance(space, spaces.Box):
        return f"Box{tuple(space.shape)}"
    return str(space)


def _pretrained_source(spec: AlgoSpec, pretrained: str) -> tuple[Path, Run | None]:
    """The model file of ``--pretrained`` (a run folder or a .zip) and its run, checked to be an allowed algo."""
    if not spec.pretrained_from:
        raise ZooError(f"--algo {spec.name} does not start from a pretrained run; drop --pretrained")
    path = Path(pretrained)
    if not path.exists():
        raise ZooError(f"--pretrained {pretrained}: no such file or run folder")
    try:
        source = Run.load(path if path.is_dir() else path.parent)
    except ZooError:
        if path.is_dir():
            raise
        source = None
    if source is not None and source.options.algo not in spec.pretrained_from:
        raise ZooError(
            f"--pretrained {pretrained} is a {source.options.algo} run; {spec.name} starts from a "
            f"{' or '.join(spec.pretrained_from)} run"
        )
    if not path.is_dir():
        return path, source
    if not source.model_path.is_file():
        raise ZooError(
            f"--pretrained {pretrained} has no final model ({source.model_path.name}): the run has not finished; "
            f"finish it with pfrl-zoo train --resume {pretrained}, or pass one of its checkpoints "
            f"(--pretrained {pretrained}/rl_model_<N>_steps.zip)"
        )
    return source.model_path, source


def check_pretrained_env(source: Run | None, env_id: str, pretrained: str) -> None:
    """:class:`ZooError` when the ``--pretrained`` run was trained on another env id (spaces may still agree)."""
    if source is not None and source.options.env_id != env_id:
        raise ZooError(
            f"--pretrained {pretrained} was trained on {source.options.env_id}, not {env_id}; "
            f"start from a run of {env_id} (or train on {source.options.env_id})"
        )


def check_model_spaces(model_path: Path, env: Any, what: str) -> None:
    """:class:`ZooError` unless the saved model's spaces are ``env``'s."""
    try:
        data, _, _ = load_from_zip_file(model_path, device="cpu")
    except (ValueError, OSError, KeyError) as error:
        raise ZooError(f"{model_path} is not a readable SB3 model ({error})") from error
    for name in ("observation_space", "action_space"):
        saved, wanted = data.get(name), getattr(env, name)
        if saved != wanted:
            shown = (describe_space(saved), describe_space(wanted))
            if shown[0] == shown[1]:  # same shape, other bounds: name where they differ
                shown = (str(saved), str(wanted))
            raise ZooError(
                f"{what} {model_path} has {name.replace('_', ' ')} {shown[0]}, but the env gives "
                f"{shown[1]}; train it on the same env (and chunk_size)"
            )


# ----------------------------------------------------------------------------------- training


def _callbacks(
    options: TrainOptions, run: Run, setup: EnvSetup, resume_step: int | None
) -> tuple[list[BaseCallback], SuccessEvalCallback | None]:
    """Progress bar, evaluation, then checkpoints (a checkpoint at an evaluation step includes that evaluation)."""
    show_bar = options.progress if options.progress is not None else sys.stderr.isatty()
    callbacks: list[BaseCallback] = [TimestepProgressBar(run.config.n_timesteps)] if show_bar else []
    eval_callback = None
    if options.eval_freq > 0:
        eval_env = setup.make()
        history = load_evaluations(run.path) if resume_step is not None else None
        eval_callback = SuccessEvalCallback(
            eval_env,
            evaluation_seeds(eval_env, options.eval_episodes),
            options.eval_freq,
            run.path,
            history=history,
            verbose=options.verbose,
            # PF-GRPO / GRPO roll out in the eval env's own member envs when chunks run whole
            on_rollout_workers=setup.execute_steps is None and setup.temporal_ensemble is None,
        )
        callbacks.append(eval_callback)
    if options.save_freq > 0:
        callbacks.append(
            CheckpointCallback(run.path, options.save_freq, verbose=options.verbose, keep=options.keep_checkpoints)
        )
    return callbacks, eval_callback


def _tensorboard_dir(options: TrainOptions, run: Run) -> Path:
    if not options.tensorboard_log:
        return run.path
    return Path(options.tensorboard_log) / options.algo / run.path.name


def _learn(
    model: BaseAlgorithm, spec: AlgoSpec, options: TrainOptions, run: Run, setup: EnvSetup, resume_step: int | None
) -> TrainResult:
    total = run.config.n_timesteps
    model.set_logger(make_run_logger(run.path, _tensorboard_dir(options, run), options.verbose, resume_step))
    callbacks, eval_callback = _callbacks(options, run, setup, resume_step)
    remaining = total - (resume_step or 0)
    _print(options, f"training {spec.name} on {options.env_id} for {remaining} {spec.timestep_unit} -> {run.path}")
    try:
        model.learn(
            remaining,
            callback=CallbackList(callbacks),
            reset_num_timesteps=resume_step is None,
        )
    except KeyboardInterrupt:
        _print(options, f"interrupted at {model.num_timesteps} {spec.timestep_unit}; saving the model")
    finally:
        if model.get_env() is not None:
            model.get_env().close()
        group_env = getattr(model, "group_env", None)  # PF-GRPO's group envs (and their worker processes)
        if group_env is not None:
            group_env.close()
    model.save(run.model_path)
    _print(options, f"saved {run.model_path} ({model.num_timesteps} {spec.timestep_unit})")
    return TrainResult(run, model, eval_callback.last_result if eval_callback is not None else None)


def _seeded(options: TrainOptions) -> TrainOptions:
    if options.seed < 0:
        options.seed = int(np.random.randint(2**31 - 1))
    set_random_seed(options.seed)
    return options


def train(options: TrainOptions) -> TrainResult:
    """Train a new run: resolve the config, make the run folder, the dataset, the env and the model, learn.

    A ``--pretrained`` pfrl-zoo run passes on its ``chunk_size`` unless ``-params`` sets one.
    """
    spec = get_algo(options.algo)
    check_env_id(options.env_id)
    check_options(options)
    config = resolve_config(
        spec, options.env_id, options.conf_file, options.hyperparams, options.env_kwargs, options.n_timesteps
    )
    pretrained, source = None, None
    if options.pretrained is not None:
        pretrained, source = _pretrained_source(spec, options.pretrained)
        check_pretrained_env(source, options.env_id, options.pretrained)
        if source is not None and "chunk_size" not in options.hyperparams:
            config.chunk_size = source.config.chunk_size
        probe = env_setup(spec, options.env_id, config).make()
        check_model_spaces(pretrained, probe, "--pretrained")
        probe.close()
    kwargs = model_kwargs(spec, config)
    plan = _demo_plan(spec, options, config)
    setup = env_setup(spec, options.env_id, config)
    options = _seeded(options)
    run = new_run(options, config)
    with run_lock(run.path), marked_failed_on_error(run):
        if plan is not None:
            kwargs[spec.dataset_arg] = _demos(plan, options, config, run)
        env, env_arguments = make_training_env(spec, setup, config.n_envs, options.seed, run.path)
        kwargs.update(env_arguments, seed=options.seed, verbose=options.verbose, device=options.device)
        if pretrained is not None:
            _print(options, f"starting from {pretrained}")
            for key in ("policy", "policy_kwargs"):  # the architecture is the checkpoint's (as rl-zoo's -i)
                kwargs.pop(key, None)
            model = spec.algo_class.from_pretrained(pretrained, env, **kwargs)
        else:
            model = spec.algo_class(env=env, **kwargs)
        return _learn(model, spec, options, run, setup, resume_step=None)


def check_options(options: TrainOptions) -> None:
    """The command line's numbers, before any work (no run folder is made for a refused command)."""
    if options.eval_episodes is not None and options.eval_episodes < 1:
        raise ZooError(f"--eval-episodes must be >= 1, got {options.eval_episodes}")
    if options.demos is not None and options.demos < 1:
        raise ZooError(f"--demos must be >= 1 episode, got {options.demos}")
    if options.demo_noise is not None and not options.demo_noise >= 0:
        raise ZooError(f"--demo-noise must be >= 0, got {options.demo_noise}")
    if options.keep_checkpoints is not None and options.keep_checkpoints < 1:
        raise ZooError(f"--keep-checkpoints must be >= 1, got {options.keep_checkpoints}")
    log_folder = Path(options.log_folder)
    if log_folder.exists() and not log_folder.is_dir():
        raise ZooError(f"-f {options.log_folder} is a file, not a folder; name a folder for the runs")
    existing = next((p for p in [log_folder, *log_folder.parents] if p.exists()), Path("."))
    if not os.access(existing, os.W_OK):
        raise ZooError(f"-f {options.log_folder}: {existing} is not writable; choose a log folder you can write")


def resume(run_dir: str | os.PathLike, n_timesteps: int | None = None) -> TrainResult:
    """Continue a run from its last complete checkpoint with its saved config and flags.

    :param n_timesteps: a new total budget (default: the run's).
    """
    run = Run.load(run_dir)
    spec = get_algo(run.options.algo)
    if n_timesteps is not None and n_timesteps != -1:
        if n_timesteps < 1:
            raise ZooError(f"-n must be a positive number of timesteps (or leave it out), got {n_timesteps}")
        run.config.n_timesteps = int(n_timesteps)
    with run_lock(run.path):
        problems: list[str] = []
        checkpoints = complete_checkpoints(run.path, problems)
        if not checkpoints:
            found = f" ({'; '.join(problems)})" if problems else ""
            raise ZooError(f"{run.path} has no complete checkpoint to resume from{found}; it needs --save-freq")
        if checkpoints[0].num_timesteps >= run.config.n_timesteps:
            raise ZooError(
                f"the last checkpoint of {run.path} is at {checkpoints[0].num_timesteps} {spec.timestep_unit}, the "
                f"run's budget is {run.config.n_timesteps}; pass a larger -n to train on"
            )
        options = run.options
        setup = env_setup(spec, options.env_id, run.config)
        for checkpoint in checkpoints:
            try:
                model = _load_checkpoint(spec, checkpoint, setup, options)
                break
            except (ZooError, ValueError, OSError, KeyError, RuntimeError, EOFError) as error:
                message = f"skipping {checkpoint.model_path.name}: it does not load ({failure_message(error)})"
                problems.append(message)
                print(message, file=sys.stderr, flush=True)
        else:
            raise ZooError(
                f"no checkpoint of {run.path} loads ({'; '.join(problems)}); delete the broken files or start a new run"
            )
        run.save_metadata(resumed=True)
        clear_failure_mark(run)
        restore_logs(checkpoint)
        env, _ = make_training_env(spec, setup, run.config.n_envs, options.seed, run.path, resume=True)
        if spec.env_input == "vec_env":
            model.set_env(env)
        _print(options, f"resuming {run.path} from {checkpoint.model_path.name}")
        if not checkpoint.restore_rng():  # a checkpoint of an older version: a fresh, reproducible draw
            set_random_seed(options.seed + checkpoint.num_timesteps)
        with marked_failed_on_error(run):
            return _learn(model, spec, options, run, setup, resume_step=checkpoint.num_timesteps)


def _load_checkpoint(spec: AlgoSpec, checkpoint: Checkpoint, setup: EnvSetup, options: TrainOptions) -> BaseAlgorithm:
    """The model of ``checkpoint`` (and its replay buffer), checked to hold the recorded step count."""
    env = setup.env_id if spec.env_input == "env_id" else None  # a VecEnv is set after the logs are cut back
    model = spec.algo_class.load(checkpoint.model_path, env=env, device=options.device)
    if checkpoint.replay_buffer_path.is_file():
        model.load_replay_buffer(checkpoint.replay_buffer_path)
    if model.num_timesteps != checkpoint.num_timesteps:
        raise ZooError(
            f"it holds {model.num_timesteps} timesteps, its record says {checkpoint.num_timesteps} (inconsistent)"
        )
    return model
