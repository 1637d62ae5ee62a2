"""Success-rate evaluation: one episode per seed, and the callback that logs it during training.

An episode succeeds when any of its steps reports success (``info["is_success"]``, or
Meta-World's ``info["success"]``), Meta-World's criterion. Seeds come from
:func:`pfrl_gym.zoo.envs.evaluation_seeds` (each Meta-World variation once).
"""

from __future__ import annotations

import time
from collections.abc import Callable, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback

from pfrl_gym.algos.groups import GroupRolloutEnv
from pfrl_gym.progress.metrics import task_success_rates
from pfrl_gym.wrappers.success import read_success
from pfrl_gym.zoo.files import replace_atomically

__all__ = [
    "EVALUATE_AT_END_ONLY",
    "EVALUATIONS_FILE",
    "EvalResult",
    "SuccessCurve",
    "SuccessEvalCallback",
    "evaluate",
    "evaluate_on_group_env",
    "load_evaluations",
    "read_success_curve",
    "task_success_rates",
]

EVALUATIONS_FILE = "evaluations.npz"
"""Evaluation history of a run (SB3 EvalCallback's names: timesteps, results, ep_lengths, successes;
plus seconds, the wall time of each evaluation, and for multi-task envs tasks, the task of each episode)."""
EVALUATE_AT_END_ONLY = 10**15
"""An ``eval_freq`` never reached: :class:`SuccessEvalCallback` then evaluates once, when training ends."""

FrameSink = Callable[[np.ndarray], None]


@dataclass
class EvalResult:
    """Outcome of one evaluation, one entry per episode.

    :param seeds: reset seeds.
    :param successes: whether the episode succeeded.
    :param returns: summed env rewards.
    :param lengths: env steps (chunks count their executed steps).
    :param tasks: the task of each episode (``env.unwrapped.task_name`` after its reset), ``None``
        when the env has no task names.
    """

    seeds: np.ndarray
    successes: np.ndarray
    returns: np.ndarray
    lengths: np.ndarray
    tasks: np.ndarray | None = None

    @property
    def success_rate(self) -> float:
        return float(self.successes.mean())

    def task_success_rates(self) -> dict[str, float]:
        """Success rate per task, in order of first appearance; empty unless the episodes span several tasks."""
        return task_success_rates(self.tasks, self.successes)

    def summary(self) -> str:
        """``success 0.84 (42/50), return 12.3 +/- 2.0, length 121`` (then ``; per task: reach-v3 0.90, ...``)."""
        text = (
            f"success {self.success_rate:.2f} ({int(self.successes.sum())}/{len(self.successes)}), "
            f"return {self.returns.mean():.2f} +/- {self.returns.std():.2f}, length {self.lengths.mean():.0f}"
        )
        per_task = self.task_success_rates()
        if per_task:
            text += "; per task: " + ", ".join(f"{task} {rate:.2f}" for task, rate in per_task.items())
        return text


def evaluate(
    model: BaseAlgorithm,
    env: gym.Env,
    seeds: Sequence[int],
    deterministic: bool = True,
    on_frame: FrameSink | None = None,
) -> EvalResult:
    """Run ``model`` for one episode per seed (``env.reset(seed=seed)``).

    :param on_frame: called with ``env.render()`` after the reset and after every step
        (an env made with ``render_mode="rgb_array"``).
    """
    successes, returns, lengths, tasks = [], [], [], []
    for seed in seeds:
        observation, _ = env.reset(seed=int(seed))
        tasks.append(getattr(env.unwrapped, "task_name", None))
        if on_frame is not None:
            on_frame(env.render())
        success, episode_return, length, done = False, 0.0, 0, False
        while not done:
            action, _ = model.predict(observation, deterministic=deterministic)
            observation, reward, terminated, truncated, info = env.step(action)
            if on_frame is not None:
                on_frame(env.render())
            success = success or read_success(info)
            episode_return += float(reward)
            length += int(info.get("chunk_steps", 1))
            done = terminated or truncated
        successes.append(success)
        returns.append(episode_return)
        lengths.append(length)
    return EvalResult(
        np.asarray(seeds, dtype=np.int64),
        np.asarray(successes, dtype=bool),
        np.asarray(returns, dtype=np.float64),
        np.asarray(lengths, dtype=np.int64),
        None if None in tasks else np.asarray(tasks, dtype=str),
    )


def evaluate_on_group_env(
    model: BaseAlgorithm, group_env: GroupRolloutEnv, seeds: Sequence[int], deterministic: bool = True
) -> EvalResult:
    """:func:`evaluate`'s episodes on the member envs of a group env (PF-GRPO's rollout workers),
    ``num_envs`` at a time, with one batched ``model.predict`` per decision step.

    The members must be the env :func:`evaluate` would get (the same id, kwargs and whole-chunk
    ``ActionChunkWrapper``): each episode then starts from the same seed's state. Actions come
    from one forward over the batch instead of one per env, so they can differ from
    :func:`evaluate`'s in the last float bits.
    """

    def act(observations: Any) -> np.ndarray:
        return model.predict(observations, deterministic=deterministic)[0]

    successes, returns, lengths, tasks = group_env.run_seeded_episodes(act, seeds)
    named = getattr(group_env.envs[0].unwrapped, "task_name", None) is not None  # as evaluate: None if unnamed
    return EvalResult(
        np.asarray(seeds, dtype=np.int64), successes, returns, lengths, np.asarray(tasks, dtype=str) if named else None
    )


def load_evaluations(run_dir: Path, up_to: int | None = None) -> dict[str, np.ndarray]:
    """A run's evaluation history (empty arrays if none), optionally only the entries at steps ``<= up_to``."""
    path = Path(run_dir) / EVALUATIONS_FILE
    if not path.is_file():
        return {"timesteps": np.zeros(0, dtype=np.int64)}
    with np.load(path) as data:
        history = {key: data[key] for key in data.files}
    if up_to is not None:
        keep = history["timesteps"] <= up_to
        history = {key: value if key == "tasks" else value[keep] for key, value in history.items()}
    return history


@dataclass
class SuccessCurve:
    """A run's success rate at each of its evaluations (read from ``evaluations.npz``).

    :param steps: the run's ``num_timesteps`` at each evaluation.
    :param success: the mean success of each evaluation.
    :param task_success: the last evaluation's success per task of a multi-task env (else empty).
    :param episodes: the episodes of the last evaluation.
    :param eval_seconds: the wall time of all evaluations together (NaN for a history without it).
    """

    steps: list[int]
    success: list[float]
    task_success: dict[str, float]
    episodes: int
    eval_seconds: float


def read_success_curve(run_dir: Path) -> SuccessCurve:
    """The success curve of a finished run; a run without any evaluation is refused."""
    history = load_evaluations(run_dir)
    if not len(history["timesteps"]):
        raise ValueError(f"{run_dir} has no evaluation in {EVALUATIONS_FILE}: the run ended before its first one")
    return SuccessCurve(
        steps=history["timesteps"].astype(int).tolist(),
        success=[float(np.mean(successes)) for successes in history["successes"]],
        task_success=task_success_rates(history.get("tasks"), history["successes"][-1]),
        episodes=int(np.size(history["successes"][-1])),
        eval_seconds=float(np.sum(history["seconds"])) if "seconds" in history else float("nan"),
    )


class SuccessEvalCallback(BaseCallback):
    """Evaluate every ``eval_freq`` timesteps and at the end of training; log ``eval/success_rate``.

    The schedule follows ``model.num_timesteps`` (not callback calls), so it means the same for
    algorithms that count env steps per vectorised step, per chunk or per gradient step, and it
    carries over a resumed run. Each evaluation records ``eval/success_rate``,
    ``eval/mean_reward`` and ``eval/mean_ep_length``, appends to ``evaluations.npz`` and keeps
    the best model (by success rate, then mean return) as ``best_model.zip``.

    :param eval_env: the evaluation env (same kwargs and wrappers as training).
    :param seeds: reset seeds of the evaluation episodes.
    :param eval_freq: timesteps between evaluations.
    :param run_dir: where ``evaluations.npz`` and ``best_model.zip`` go.
    :param deterministic: deterministic actions (Meta-World's protocol).
    :param history: a resumed run's earlier evaluations (:func:`load_evaluations`).
    :param on_rollout_workers: run the episodes on the model's rollout worker processes when it
        has them (``model.group_env`` a :class:`~pfrl_gym.algos.rollout_workers.WorkerGroupRolloutEnv`,
        PF-GRPO / GRPO with ``n_workers > 1``; :func:`evaluate_on_group_env`), else on ``eval_env``.
        Only for an ``eval_env`` that is the group env's member env (whole chunks).
    """

    def __init__(
        self,
        eval_env: gym.Env,
        seeds: Sequence[int],
        eval_freq: int,
        run_dir: Path,
        deterministic: bool = True,
        history: dict[str, np.ndarray] | None = None,
        verbose: int = 1,
        on_rollout_workers: bool = False,
    ):
        super().__init__(verbose)
        self.on_rollout_workers = bool(on_rollout_workers)
        if eval_freq < 1:
            raise ValueError(f"eval_freq must be >= 1 timestep, got {eval_freq}")
        self.eval_env = eval_env
        self.seeds = list(seeds)
        self.eval_freq = int(eval_freq)
        self.run_dir = Path(run_dir)
        self.deterministic = deterministic
        self._history: dict[str, list[Any]] = {
            "timesteps": [],
            "results": [],
            "ep_lengths": [],
            "successes": [],
            "seconds": [],
        }
        if history is not None and len(history["timesteps"]):
            unknown_seconds = np.full(len(history["timesteps"]), np.nan)  # histories written before "seconds"
            for key in self._history:
                self._history[key] = list(history.get(key, unknown_seconds))
        self.last_result: EvalResult | None = None
        self._next_eval = 0

    @property
    def best_score(self) -> tuple[float, float]:
        if not self._history["timesteps"]:
            return (-np.inf, -np.inf)
        scores = [
            (float(np.mean(s)), float(np.mean(r)))
            for s, r in zip(self._history["successes"], self._history["results"], strict=True)
        ]
        return max(scores)

    def _on_training_start(self) -> None:
        self._next_eval = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq

    def _on_step(self) -> bool:
        if self.num_timesteps >= self._next_eval:
            self.evaluate_now()
            self._next_eval = (self.num_timesteps // self.eval_freq + 1) * self.eval_freq
        return True

    def _on_training_end(self) -> None:
        evaluated = self._history["timesteps"]
        if not evaluated or evaluated[-1] != self.num_timesteps:
            self.evaluate_now()

    def _rollout_workers(self) -> GroupRolloutEnv | None:
        if not self.on_rollout_workers:
            return None
        from pfrl_gym.algos.rollout_workers import WorkerGroupRolloutEnv

        group_env = getattr(self.model, "group_env", None)
        if not isinstance(group_env, WorkerGroupRolloutEnv):
            return None
        same_spaces = (group_env.observation_space, group_env.action_space) == (
            self.eval_env.observation_space,
            self.eval_env.action_space,
        )
        return group_env if same_spaces else None  # e.g. rollouts without instructions: the eval env's own

    def evaluate_now(self) -> EvalResult:
        """Evaluate the current model now, log, save the history and maybe the best model."""
        best_before = self.best_score
        started = time.perf_counter()
        workers = self._rollout_workers()
        if workers is not None:
            result = evaluate_on_group_env(self.model, workers, self.seeds, self.deterministic)
        else:
            result = evaluate(self.model, self.eval_env, self.seeds, self.deterministic)
        self.last_result = result
        for key, value in (
            ("seconds", time.perf_counter() - started),
            ("timesteps", self.num_timesteps),
            ("results", result.returns),
            ("ep_lengths", result.lengths),
            ("successes", result.successes),
        ):
            self._history[key].append(value)
        arrays = {key: np.asarray(v) for key, v in self._history.items()}
        if result.tasks is not None:  # the same seeds every time, so one row of task names serves all
            arrays["tasks"] = result.tasks
        # atomic: a run killed while it evaluates keeps its earlier history and best model intact
        replace_atomically(lambda tmp: np.savez(tmp, **arrays), self.run_dir / EVALUATIONS_FILE)
        if (result.success_rate, float(result.returns.mean())) > best_before:
            replace_atomically(self.model.save, self.run_dir / "best_model.zip")
        self.logger.record("eval/success_rate", result.success_rate)
        self.logger.record("eval/mean_reward", float(result.returns.mean()))
        self.logger.record("eval/mean_ep_length", float(result.lengths.mean()))
        for task, rate in result.task_success_rates().items():
            self.logger.record(f"eval/success_rate/{task}", rate)
        self.logger.record("time/total_timesteps", self.num_timesteps, exclude="tensorboard")
        self.logger.dump(self.num_timesteps)
        if self.verbose:
            print(f"eval at {self.num_timesteps} timesteps: {result.summary()}", flush=True)
        return result
