"""``pfrl-zoo plot``: learning curves of runs, and the learned Progress Field along episodes.

``curves`` draws one line per run from the run folder's records:

- ``eval/success_rate``, ``eval/mean_reward``, ``eval/mean_ep_length``: ``evaluations.npz``;
- ``train/episode_reward``: the training monitors (``*.monitor.csv``), a moving average;
- any other key: that column of ``progress.csv`` against ``time/total_timesteps``
  (``time/gradient_steps`` for the offline algorithms).

``value`` draws ``V_bar(o_t, o_g)`` (eq. progress_value, target head, as the advantage reads
it) along chosen episodes, in action chunks: the picture the paper uses to show progress
(a rise at the learned pace towards 0 at the goal), stalls (flat stretches) and recovery.
The goal is the episode's own terminal for successes and the task prototype for failures
(eq. progress_advantage). The dashed line of a success is the calibrated ideal ``-d(t, g)``.

``goal_value_grid`` / ``plot_goal_value_maps`` draw ``V_bar(ag, g)`` over achieved-goal space
for one goal (a maze's floor, with its walls): how far the field thinks each place is from the
goal (``benchmarks/bench_goal_envs.py`` draws them at points of SAC training).
"""

from __future__ import annotations

import csv
import os
from collections.abc import Sequence
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402

from pfrl_gym.data.demos import load_demos  # noqa: E402
from pfrl_gym.data.trajectory import Trajectory  # noqa: E402
from pfrl_gym.progress import ProgressField  # noqa: E402
from pfrl_gym.wrappers.instruction import flatten_observations  # noqa: E402
from pfrl_gym.wrappers.success import read_success  # noqa: E402
from pfrl_gym.zoo.algos import get_algo  # noqa: E402
from pfrl_gym.zoo.envs import evaluation_seeds  # noqa: E402
from pfrl_gym.zoo.errors import ZooError  # noqa: E402
from pfrl_gym.zoo.evaluation import load_evaluations  # noqa: E402
from pfrl_gym.zoo.runs import Run  # noqa: E402

__all__ = [
    "curve",
    "goal_value_grid",
    "plot_curves",
    "plot_goal_value_maps",
    "plot_value",
    "rollout_episode",
    "value_episodes",
]

_EVAL_KEYS = {"eval/success_rate": "successes", "eval/mean_reward": "results", "eval/mean_ep_length": "ep_lengths"}
_MONITOR_KEY = "train/episode_reward"
_STEP_COLUMNS = ("time/total_timesteps", "time/gradient_steps")


def _progress_curve(run_dir: Path, key: str) -> tuple[np.ndarray, np.ndarray]:
    path = run_dir / "progress.csv"
    if not path.is_file():
        return np.zeros(0), np.zeros(0)
    steps, values = [], []
    with path.open() as file:
        for row in csv.DictReader(file):
            value = row.get(key, "")
            step = next((row[c] for c in _STEP_COLUMNS if row.get(c)), "")
            if value != "" and step != "":
                steps.append(float(step))
                values.append(float(value))
    return np.asarray(steps), np.asarray(values)


def _monitor_curve(run_dir: Path, window: int = 20) -> tuple[np.ndarray, np.ndarray]:
    files = sorted(run_dir.glob("*.monitor.csv"))
    steps, rewards = [], []
    for path in files:
        with path.open() as file:
            rows = list(csv.DictReader(line for line in file if not line.startswith("#")))
        lengths = np.cumsum([float(row["l"]) for row in rows]) * len(files)  # envs step in lockstep
        steps += lengths.tolist()
        rewards += [float(row["r"]) for row in rows]
    if not steps:
        return np.zeros(0), np.zeros(0)
    order = np.argsort(steps)
    steps_sorted, rewards_sorted = np.asarray(steps)[order], np.asarray(rewards)[order]
    kernel = np.ones(min(window, len(rewards_sorted))) / min(window, len(rewards_sorted))
    smoothed = np.convolve(rewards_sorted, kernel, mode="valid")
    return steps_sorted[len(steps_sorted) - len(smoothed) :], smoothed


def curve(run_dir: str | os.PathLike, key: str = "eval/success_rate") -> tuple[np.ndarray, np.ndarray]:
    """``(timesteps, values)`` of ``key`` in one run (see the module docstring for the sources)."""
    run_dir = Path(run_dir)
    if key in _EVAL_KEYS:
        history = load_evaluations(run_dir)
        if not len(history["timesteps"]):
            return np.zeros(0), np.zeros(0)
        return history["timesteps"].astype(float), history[_EVAL_KEYS[key]].reshape(len(history["timesteps"]), -1).mean(
            1
        )
    if key == _MONITOR_KEY:
        return _monitor_curve(run_dir)
    return _progress_curve(run_dir, key)


def plot_curves(
    run_dirs: Sequence[str | os.PathLike], output: str | os.PathLike, key: str = "eval/success_rate"
) -> Path:
    """One line of ``key`` per run, saved as a PNG."""
    runs = [Run.load(run_dir) for run_dir in run_dirs]
    figure, axes = plt.subplots(figsize=(7, 4.5))
    units = set()
    plotted = 0
    for run in runs:
        steps, values = curve(run.path, key)
        units.add(get_algo(run.options.algo).timestep_unit)
        if len(steps) == 0:
            print(f"{run.path}: no {key} records, skipped")
            continue
        axes.plot(steps, values, marker="o" if len(steps) < 30 else None, label=f"{run.options.algo}: {run.path.name}")
        plotted += 1
    if plotted == 0:
        plt.close(figure)
        raise ZooError(f"none of the runs has {key} records; evaluate during training (--eval-freq) or pick --key")
    axes.set_xlabel(" / ".join(sorted(units)))
    axes.set_ylabel(key)
    if key == "eval/success_rate":
        axes.set_ylim(-0.02, 1.02)
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    axes.set_title(", ".join(sorted({run.options.env_id for run in runs})))
    return _save(figure, output)


def _save(figure: plt.Figure, output: str | os.PathLike) -> Path:
    output = Path(output)
    output.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(output, dpi=120)
    plt.close(figure)
    print(f"plot: {output}")
    return output


def rollout_episode(model, env, seed: int, deterministic: bool) -> Trajectory:
    """One episode of ``model`` at the decision steps, in the policy's flat layout.

    ``info["rewards"]`` holds the env reward of each decision step (summed over its chunk).
    """
    observation, _ = env.reset(seed=int(seed))
    rows, rewards, success, done = [observation], [], False, False
    while not done:
        action, _ = model.predict(observation, deterministic=deterministic)
        observation, reward, terminated, truncated, info = env.step(action)
        rows.append(observation)
        rewards.append(float(reward))
        success = success or read_success(info)
        done = terminated or truncated
    if isinstance(rows[0], dict):
        batch = {key: np.stack([row[key] for row in rows]) for key in rows[0]}
    else:
        batch = np.stack(rows)
    flat = flatten_observations(env.observation_space, batch)
    task = str(getattr(env.unwrapped, "task_name", env.spec.id if env.spec else "task"))
    return Trajectory(flat, success, task, info={"seed": int(seed), "rewards": np.asarray(rewards)})


def value_episodes(
    run: Run,
    seeds: Sequence[int] | None = None,
    deterministic: bool = True,
    dataset: str | None = None,
    episodes: Sequence[int] = (0, 1, 2),
    load: str = "final",
) -> list[tuple[str, Trajectory, np.ndarray]]:
    """``(label, trajectory, values per chunk)`` of the chosen episodes under the run's Progress Field.

    Rollouts give one row per chunk; dataset episodes one row per env step, so their
    values are read every ``chunk_size`` rows.
    """
    from pfrl_gym.algos.common import as_policy_trajectory
    from pfrl_gym.zoo.enjoy import load_run_model

    model, setup = load_run_model(run, load)
    field = getattr(model, "progress_field", None)
    if field is None:
        raise ZooError(f"{run.path} is a {run.options.algo} run, which has no Progress Field; use a PF run")
    # the field reads the policy trunk's readout or the raw observation (``features`` of PF-AWR and PF-GRPO)
    encoder = model.policy.flat_encoder if getattr(model, "features", "raw") == "policy" else None
    env = setup.make()
    chosen: list[tuple[str, Trajectory, int]] = []
    if dataset is not None:
        demos = load_demos(dataset)
        for index in episodes:
            if not 0 <= index < len(demos):
                raise ZooError(f"dataset {dataset} has {len(demos)} episodes; episode {index} does not exist")
            trajectory = as_policy_trajectory(demos[index], env.observation_space)
            chosen.append((f"demo {index}", trajectory, setup.chunk_size or 1))
    else:
        for seed in seeds if seeds is not None else evaluation_seeds(env, 3):
            chosen.append((f"seed {seed}", rollout_episode(model, env, seed, deterministic), 1))
    env.close()
    values = field.trajectory_values([trajectory for _, trajectory, _ in chosen], encoder)
    results = []
    for (label, trajectory, stride), value in zip(chosen, values, strict=True):
        if value is None:
            print(f"{label}: a failure, and the field has no goal prototype for {trajectory.task!r} yet; skipped")
            continue
        rows = np.r_[np.arange(0, len(value) - 1, stride), len(value) - 1]
        results.append((label, trajectory, value[rows]))
    return results


def plot_value(
    run_dir: str | os.PathLike,
    output: str | os.PathLike,
    seeds: Sequence[int] | None = None,
    deterministic: bool = True,
    dataset: str | None = None,
    episodes: Sequence[int] = (0, 1, 2),
    load: str = "final",
) -> Path:
    """``V_bar(o_t, o_g)`` along the chosen episodes (rollouts from ``seeds`` or ``dataset`` episodes), as a PNG."""
    run = Run.load(run_dir)
    chosen = value_episodes(run, seeds, deterministic, dataset, episodes, load)
    if not chosen:
        raise ZooError("no episode could be scored (all failures without a goal prototype); pick other episodes")
    figure, axes = plt.subplots(figsize=(7, 4.5))
    for label, trajectory, values in chosen:
        chunks = np.arange(len(values))
        outcome = "success" if trajectory.success else "failure"
        (line,) = axes.plot(chunks, values, marker=".", label=f"{label} ({outcome})")
        if trajectory.success:
            axes.plot(chunks, chunks - chunks[-1], linestyle="--", linewidth=0.8, color=line.get_color())
    axes.axhline(0.0, color="black", linewidth=0.6)
    axes.set_xlabel("action chunk t")
    axes.set_ylabel("V(o_t, o_g)  (minus chunks to the goal)")
    axes.set_title(f"Progress Field of {run.options.algo} on {run.options.env_id}")
    axes.grid(alpha=0.3)
    axes.legend(fontsize=8)
    return _save(figure, output)


def goal_value_grid(
    field: ProgressField, goal: np.ndarray, low: Sequence[float], high: Sequence[float], resolution: int = 60
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """``V_bar(ag, g)`` (eq. progress_value, target head) over a grid of achieved goals for one goal.

    The grid spans the first two coordinates from ``low`` to ``high``; any further coordinate
    is held at the goal's. Returns ``(xs, ys, values)`` with ``values[j, i]`` at ``(xs[i], ys[j])``.
    """
    goal = np.asarray(goal, np.float32).ravel()
    xs = np.linspace(low[0], high[0], resolution, dtype=np.float32)
    ys = np.linspace(low[1], high[1], resolution, dtype=np.float32)
    points = np.repeat(goal[None], resolution * resolution, axis=0)
    points[:, 0], points[:, 1] = (a.ravel() for a in np.meshgrid(xs, ys))
    return xs, ys, field.value(points, goal, target=True).reshape(resolution, resolution)


def plot_goal_value_maps(
    maps: Sequence[tuple[str, np.ndarray, np.ndarray, np.ndarray]],
    goal: np.ndarray,
    output: str | os.PathLike,
    walls: Sequence[tuple[float, float, float, float]] = (),
    title: str = "",
) -> Path:
    """Heat maps of :func:`goal_value_grid` outputs side by side (``(label, xs, ys, values)`` each), as a PNG.

    ``walls`` are ``(x_min, y_min, width, height)`` rectangles drawn over the maps (a maze's
    blocked cells); the goal is marked with a star. A field that learned the task shows values
    that fall with the distance *around* the walls, not through them.
    """
    figure, axes = plt.subplots(1, len(maps), figsize=(4.2 * len(maps), 3.8), squeeze=False)
    for axis, (label, xs, ys, values) in zip(axes[0], maps, strict=True):
        image = axis.pcolormesh(xs, ys, values, shading="auto", cmap="viridis")
        for x, y, width, height in walls:
            axis.add_patch(plt.Rectangle((x, y), width, height, color="0.25", alpha=0.85))
        axis.plot(goal[0], goal[1], marker="*", markersize=14, color="red")
        axis.set_title(label, fontsize=9)
        axis.set_aspect("equal")
        figure.colorbar(image, ax=axis, fraction=0.046)
    if title:
        figure.suptitle(title, fontsize=10)
    return _save(figure, output)
