"""``pfrl-zoo enjoy``: evaluate a trained run (success rate over N episodes) and optionally film it.

The evaluation env is the run's own (its env kwargs and wrappers, from ``config.yml``), the
seeds those of training-time evaluation (:func:`pfrl_gym.zoo.envs.evaluation_seeds`), so the
number printed here is the number ``eval/success_rate`` logged.
"""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from pfrl_gym.zoo.algos import get_algo
from pfrl_gym.zoo.envs import EnvSetup, evaluation_seeds
from pfrl_gym.zoo.errors import ZooError
from pfrl_gym.zoo.evaluation import EvalResult, evaluate
from pfrl_gym.zoo.runs import Run
from pfrl_gym.zoo.train import check_model_spaces, env_setup

__all__ = ["enjoy", "load_run_model", "write_video"]


def load_run_model(run: Run, load: str = "final") -> tuple[BaseAlgorithm, EnvSetup]:
    """The run's ``final``/``best``/``last-checkpoint`` model and the env setup it acts in."""
    spec = get_algo(run.options.algo)
    setup = env_setup(spec, run.options.env_id, run.config)
    path = run.model_file(load)
    probe = setup.make()
    check_model_spaces(path, probe, "model")
    probe.close()
    return spec.algo_class.load(path, device=run.options.device), setup


def write_video(frames: list[np.ndarray], path: str | os.PathLike, fps: float) -> None:
    """Write RGB frames to an mp4 (moviepy, the writer Gymnasium's RecordVideo uses)."""
    try:
        from moviepy import ImageSequenceClip
    except ImportError as error:
        raise ZooError("--video needs moviepy: pip install moviepy (the success rate above stands)") from error
    Path(path).parent.mkdir(parents=True, exist_ok=True)
    ImageSequenceClip(list(frames), fps=fps).write_videofile(str(path), logger=None)


def _film(model: BaseAlgorithm, setup: EnvSetup, seeds: list[int], deterministic: bool, path: str) -> None:
    frames: list[np.ndarray] = []
    try:
        env = setup.make(render_mode="rgb_array")
        evaluate(model, env, seeds, deterministic, on_frame=frames.append)
    except (RuntimeError, TypeError, ValueError) as error:
        raise ZooError(
            f"rendering {setup.env_id} failed ({error}); no video written (the success rate above stands)"
        ) from error
    fps = float(env.metadata.get("render_fps", 30)) / (setup.chunk_size or 1)
    env.close()
    write_video(frames, path, fps=max(fps, 1.0))
    print(f"video: {path} ({len(frames)} frames, {len(seeds)} episode(s))")


def enjoy(
    run_dir: str | os.PathLike,
    load: str = "final",
    n_episodes: int | None = None,
    deterministic: bool = True,
    video: str | None = None,
    video_episodes: int = 1,
) -> EvalResult:
    """Evaluate the run in ``run_dir``, print its success rate and optionally write a video.

    :param load: ``final``, ``best`` or ``last-checkpoint``.
    :param n_episodes: evaluation episodes (default: each task variation once, else 20).
    :param deterministic: use the policy's mode (the evaluation protocol) rather than samples.
    :param video: mp4 path for the first ``video_episodes`` episodes (rendered in a second pass).
    """
    run = Run.load(run_dir)
    model, setup = load_run_model(run, load)
    env = setup.make()
    seeds = evaluation_seeds(env, n_episodes)
    result = evaluate(model, env, seeds, deterministic)
    env.close()
    mode = "deterministic" if deterministic else "stochastic"
    print(f"{run.options.algo} on {run.options.env_id} ({load} model of {run.path}, {mode}):")
    print(f"success rate: {result.success_rate:.3f} ({int(result.successes.sum())}/{len(seeds)} episodes)")
    print(f"mean return {result.returns.mean():.2f} +/- {result.returns.std():.2f}, length {result.lengths.mean():.0f}")
    if video is not None:
        _film(model, setup, seeds[: max(video_episodes, 1)], deterministic, video)
    return result
