"""Sparse goal envs: SAC with and without ProgressRewardWrapper, with and without HER (issue #20).

    python benchmarks/bench_goal_envs.py [--envs PointMaze_UMaze-v3 ...] [--seeds 5] [--jobs 2]
        [--steps N] [--report-only]

Arms, all SB3 SAC with its defaults (``MultiInputPolicy``, gamma 0.99, 1 gradient step per env step)
except ``learning_starts``: one full episode (at least 100 steps), which HER needs, for every arm:

- ``sac``: the env's sparse reward;
- ``sac_progress``: ``ProgressRewardWrapper(env, mode="add", gamma=0.99)`` (the field learns online
  from hindsight-relabelled episodes, its defaults otherwise);
- ``sac_her``: ``HerReplayBuffer`` (``future``, 4 sampled goals);
- ``sac_her_progress``: both; HER's relabelled transitions get the progress term of their new
  goal through the wrapper's ``compute_reward`` (``copy_info_dict=True``).

Variant arms (``--arms``): ``sac_progress_terminal`` and ``sac_her_progress_terminal``, the progress
arms with the field's eq. pf_step exact for the hindsight successes (``success_targets="terminal"``,
the paper's calibration and the wrapper's default before it became ``"upper"``);
``sac_progress_replay`` and ``sac_her_progress_replay``, the progress arms with
:class:`~pfrl_gym.wrappers.ProgressReplayBuffer` (every sampled transition re-scored by the current
field, real ones included; ``n_sampled_goal`` 0 and 4); ``sac_progress_tau005`` and
``sac_her_progress_tau005``, the progress arms with the target head's soft-update rate the wrapper's
goal-env fields had before session 36 (0.005, the paper's; now 0.05) and without the ``"stitch"`` term;
``sac_progress_nostitch`` and ``sac_her_progress_nostitch``, the progress arms without the field's
``"stitch"`` term (expectile TD toward goals drawn from any stored episode, HILP's goal sampling), a
wrapper default since session 36; ``sac_progress_discounted`` and ``sac_her_progress_discounted``, the
progress arms with the potential ``Phi = -(1 - gamma^d) / (1 - gamma)`` of the field's step count
``d = -V`` (``potential="discounted"``) instead of ``Phi = V``; ``sac_progress_perstep`` and
``sac_her_progress_perstep``, the progress arms with the field trained a quarter update per env step
(``updates_per_step=0.25``) instead of 50 updates per finished episode; ``sac_progress_gamma1`` and
``sac_her_progress_gamma1``, the progress arms with the wrapper's own default ``gamma=1``: the reward
gets the paper's undiscounted ``A = -1 + V(s') - V(s)``, which is not potential-based shaping under
SAC's 0.99 (that adds ``(1 - 0.99) d(s')``, a reward for being far that makes the optimal action gap
shrink as ``0.99^d``), but whose shortest-path steps score the most (0 each) for a true distance;
``sac_progress_gamma1_perstep1``, that with one field update per env step (``updates_per_step=1``);
``sac_progress_gamma1_tau0p2`` and ``sac_her_progress_gamma1_tau0p2``, the ``_gamma1`` arms with the
field's target head at soft-update rate 0.2 (``field_kwargs={"target_tau": 0.2}``) instead of 0.05;
``sac_progress_gamma1_tau0p1``, the rate between the two (0.2 won on UMaze and lost on Medium).
The ``_terminal`` and ``_replay`` runs in ``benchmarks/goal-envs`` predate both changes (target rate
0.005, no stitch; their ``result.json`` holds the field config).

Each run evaluates the deterministic policy on ``--eval-episodes`` fresh episodes (reset seeds
10_000 + i, the same for every arm) at ``--curve-points`` points; success is the env's
``success`` / ``is_success`` at the episode's end. Wall time is the training time without the
evaluations. Runs are kept in ``benchmarks/goal-envs/<env>/<arm>/seed<k>/result.json`` (a rerun
resumes); progress arms on the mazes also save ``value_map.png`` (``V(ag, g)`` over the maze for
the first evaluation goal, at three points of training). Writes ``benchmarks/goal_envs.md``.
"""

from __future__ import annotations

import argparse
import json
import math
import multiprocessing
import os
import signal
import sys
import time
from pathlib import Path

import gymnasium as gym
import numpy as np
from _report import BENCHMARK_DIR, write_report

ENV_STEPS = {  # default budgets per env
    "PointMaze_UMaze-v3": 20_000,  # every UMaze run in goal-envs/ (SAC + HER is at its plateau, ~0.8, by 12k)
    "PointMaze_Medium-v3": 100_000,
    "FetchReach-v4": 10_000,
    "FetchPush-v4": 200_000,
}
ARMS = ("sac", "sac_progress", "sac_her", "sac_her_progress")
VARIANT_ARMS = (
    "sac_progress_terminal",
    "sac_her_progress_terminal",
    "sac_progress_replay",
    "sac_her_progress_replay",
    "sac_progress_tau005",
    "sac_her_progress_tau005",
    "sac_progress_nostitch",
    "sac_her_progress_nostitch",
    "sac_progress_discounted",
    "sac_her_progress_discounted",
    "sac_progress_perstep",
    "sac_her_progress_perstep",
    "sac_progress_gamma1",
    "sac_her_progress_gamma1",
    "sac_progress_gamma1_perstep1",
    "sac_progress_gamma1_tau0p2",
    "sac_her_progress_gamma1_tau0p2",
    "sac_progress_gamma1_tau0p1",
)
#: wrapper options of the variant arms, by name suffix (the other arms use the wrapper's defaults)
VARIANT_OPTIONS: dict[str, dict] = {
    "_terminal": {"field_kwargs": {"success_targets": "terminal"}},
    # the wrapper's field before session 36
    "_tau005": {"field_kwargs": {"target_tau": 0.005, "losses": ("td", "step", "sub")}},
    # TD toward each episode's own terminal and subgoals only
    "_nostitch": {"field_kwargs": {"losses": ("td", "step", "sub")}},
    # Phi = -(1 - gamma^d) / (1 - gamma) of the field's steps d, not Phi = V = -d
    "_discounted": {"potential": "discounted"},
    # a quarter field update per env step, not 50 per finished episode (1 per step on Fetch's 50-step episodes)
    "_perstep": {"updates_per_step": 0.25},
    # the paper's undiscounted A = -1 + V(s') - V(s) as the reward (the wrapper's default gamma), not
    # potential-based shaping under SAC's 0.99
    "_gamma1": {"gamma": 1.0},
    # gamma 1 with one field update per env step (six times the default's on UMaze's 300-step timeouts): the
    # field's scale grows about target_tau steps per update by TD, so its far corners resolve sooner
    "_gamma1_perstep1": {"gamma": 1.0, "updates_per_step": 1.0},
    # gamma 1 with the field's target head at soft-update rate 0.2 instead of 0.05: the scale grows by TD about
    # target_tau steps per update, and offline on UMaze's random-walk data (probes/maze_scale_probe.log, session
    # 40) rate 0.2 orders the maze at Spearman 0.95 after 500 updates where 0.05 needs 2000
    "_gamma1_tau0p2": {"gamma": 1.0, "field_kwargs": {"target_tau": 0.2}},
    # between the two: 0.2 met UMaze's 20k goal and ended below 0.05 on 4 of 5 Medium seeds (notes, session 41)
    "_gamma1_tau0p1": {"gamma": 1.0, "field_kwargs": {"target_tau": 0.1}},
}
RUNS = Path(os.environ.get("PFRL_GOAL_ENV_RUNS", BENCHMARK_DIR / "goal-envs"))
EVAL_SEED = 10_000


def make_env(env_id: str) -> gym.Env:
    import gymnasium_robotics

    gym.register_envs(gymnasium_robotics)
    kwargs = {"continuing_task": False} if env_id.startswith("PointMaze") else {}
    return gym.make(env_id, **kwargs)


def evaluate(model, env_id: str, episodes: int) -> float:
    from pfrl_gym.wrappers.success import read_success

    env = make_env(env_id)
    successes = []
    for i in range(episodes):
        obs, _ = env.reset(seed=EVAL_SEED + i)
        done, info = False, {}
        while not done:
            obs, _, terminated, truncated, info = env.step(model.predict(obs, deterministic=True)[0])
            done = terminated or truncated
        successes.append(read_success(info))
    return float(np.mean(successes))


def maze_walls(env: gym.Env) -> list[tuple[float, float, float, float]]:
    maze = env.unwrapped.maze
    size = maze.maze_size_scaling
    walls = []
    for row, cells in enumerate(maze.maze_map):
        for col, cell in enumerate(cells):
            if cell == 1:
                x, y = maze.cell_rowcol_to_xy(np.array([row, col]))
                walls.append((x - size / 2, y - size / 2, size, size))
    return walls


def run_one(env_id: str, arm: str, seed: int, steps: int, curve_points: int, eval_episodes: int) -> dict:
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.her import HerReplayBuffer

    from pfrl_gym.wrappers import ProgressRewardWrapper
    from pfrl_gym.zoo.plot import goal_value_grid

    torch.set_num_threads(1)
    folder = RUNS / env_id / arm / f"seed{seed}"
    folder.mkdir(parents=True, exist_ok=True)
    env = make_env(env_id)
    progress = "progress" in arm
    if progress:
        options = next((kw for suffix, kw in VARIANT_OPTIONS.items() if arm.endswith(suffix)), {})
        env = ProgressRewardWrapper(env, mode="add", **{"gamma": 0.99, **options})
    kwargs = {}
    if arm.endswith("_replay"):
        from pfrl_gym.wrappers import ProgressReplayBuffer

        n_sampled_goal = 4 if "her" in arm else 0
        kwargs = dict(
            replay_buffer_class=ProgressReplayBuffer, replay_buffer_kwargs=dict(n_sampled_goal=n_sampled_goal)
        )
    elif "her" in arm:
        kwargs = dict(
            replay_buffer_class=HerReplayBuffer,
            replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future", copy_info_dict=progress),
        )
    # HER samples only from finished episodes: every arm starts learning after one full episode
    learning_starts = max(100, env.spec.max_episode_steps or 0)
    model = SAC("MultiInputPolicy", env, learning_starts=learning_starts, seed=seed, device="cpu", verbose=0, **kwargs)
    eval_steps = sorted({int(round(steps * k / curve_points)) for k in range(1, curve_points + 1)})
    curve: list[tuple[int, float]] = []
    maps: list[tuple[str, np.ndarray, np.ndarray, np.ndarray]] = []
    eval_seconds = [0.0]
    maze = env_id.startswith("PointMaze")
    probe = make_env(env_id)
    goal = probe.reset(seed=EVAL_SEED)[0]["desired_goal"]
    if maze:  # the maze's floor is centred on the origin
        cells = np.array([len(probe.unwrapped.maze.maze_map[0]), len(probe.unwrapped.maze.maze_map)])
        half = cells * probe.unwrapped.maze.maze_size_scaling / 2
    map_steps = {eval_steps[len(eval_steps) // 3 - 1], eval_steps[2 * len(eval_steps) // 3 - 1], eval_steps[-1]}

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps in eval_steps:
                start = time.perf_counter()
                curve.append((self.num_timesteps, evaluate(self.model, env_id, eval_episodes)))
                field = env.progress_field if progress else None
                if maze and field is not None and self.num_timesteps in map_steps:
                    maps.append((f"{self.num_timesteps:,} steps", *goal_value_grid(field, goal, -half, half)))
                eval_seconds[0] += time.perf_counter() - start
                print(f"{env_id} {arm} seed {seed}: {curve[-1][0]:,} steps, success {curve[-1][1]:.2f}", flush=True)
            return True

    start = time.perf_counter()
    model.learn(steps, callback=Evaluate())
    wall = time.perf_counter() - start - eval_seconds[0]
    if maps:
        from pfrl_gym.zoo.plot import plot_goal_value_maps

        plot_goal_value_maps(
            maps, goal, folder / "value_map.png", maze_walls(probe), f"V(ag, g) of {arm} on {env_id}, seed {seed}"
        )
    from pfrl_gym.zoo.provenance import git_commit

    result = {
        "commit": git_commit(Path(__file__).resolve().parent),
        "field_config": dict(vars(env.progress_field.config)) if progress else None,
        "potential": env.shaper.potential if progress else None,
        "shaping_gamma": env.shaper.gamma if progress else None,
        "field_schedule": (
            {"gradient_steps": env.shaper.gradient_steps, "updates_per_step": env.shaper.updates_per_step}
            if progress
            else None
        ),
        "field_updates": env.progress_field.num_updates if progress else None,
        "env": env_id,
        "arm": arm,
        "seed": seed,
        "steps": steps,
        "curve": curve,
        "final": curve[-1][1],
        "train_seconds": wall,
        "eval_episodes": eval_episodes,
    }
    (folder / "result.json").write_text(json.dumps(result, indent=1))
    print(f"{env_id} {arm} seed {seed}: final {result['final']:.2f}, {wall:.0f} s", flush=True)
    return result


def _run(job: tuple) -> dict:
    return run_one(*job)


def load_results(envs: list[str], arms: list[str], seeds: int, steps: int | None) -> dict:
    """The finished runs of this protocol (a run of another step budget is not one of them)."""
    results = {}
    for env_id in envs:
        for arm in arms:
            for seed in range(seeds):
                path = RUNS / env_id / arm / f"seed{seed}" / "result.json"
                if path.exists():
                    result = json.loads(path.read_text())
                    if result["steps"] == (steps or ENV_STEPS[env_id]):
                        results[env_id, arm, seed] = result
    return results


def steps_to(curve: list, level: float = 0.8) -> int | None:
    return next((step for step, success in curve if success >= level), None)


def steps_or_never(curve: list, level: float = 0.8) -> float:
    """:func:`steps_to`, with a run that never gets there at infinity (so it sorts and compares last)."""
    step = steps_to(curve, level)
    return math.inf if step is None else float(step)


def no_later_than(env_id: str, arm: str, reference: str, results: dict) -> str:
    """On how many seeds run by both arms ``arm`` reaches 0.8 at or before ``reference`` ("k/n").

    Paired by seed (the same evaluation goals and env seeds); a seed where neither gets there counts as a tie,
    one where only the reference gets there as a loss.
    """
    seeds = sorted(s for e, a, s in results if e == env_id and a == arm and (env_id, reference, s) in results)
    if not seeds:
        return "–"
    wins = sum(
        steps_or_never(results[env_id, arm, s]["curve"]) <= steps_or_never(results[env_id, reference, s]["curve"])
        for s in seeds
    )
    return f"{wins}/{len(seeds)}"


def plot_curves(env_id: str, arms: list[str], results: dict) -> Path:
    from pfrl_gym.zoo.plot import plt

    figure, axis = plt.subplots(figsize=(6, 4))
    for arm in arms:
        runs = [r for (e, a, _), r in results.items() if e == env_id and a == arm]
        if not runs:
            continue
        steps = [s for s, _ in runs[0]["curve"]]
        success = np.array([[v for _, v in r["curve"]] for r in runs if len(r["curve"]) == len(steps)])
        mean = success.mean(axis=0)
        axis.plot(steps, mean, marker=".", label=f"{arm} ({len(success)} seeds)")
        if len(success) > 1:
            axis.fill_between(steps, success.min(axis=0), success.max(axis=0), alpha=0.15)
    axis.set_xlabel("env steps")
    axis.set_ylabel("success (deterministic)")
    axis.set_ylim(-0.02, 1.02)
    axis.set_title(env_id)
    axis.grid(alpha=0.3)
    axis.legend(fontsize=8)
    # beside the report (this checkout's benchmarks/), not in RUNS: a run from another checkout that shares
    # RUNS through PFRL_GOAL_ENV_RUNS plots only its own arms and must not overwrite the full report's curves
    path = BENCHMARK_DIR / "goal-envs" / f"curves_{env_id}.png"
    path.parent.mkdir(parents=True, exist_ok=True)
    figure.tight_layout()
    figure.savefig(path, dpi=110)
    plt.close(figure)
    return path


def report(envs: list[str], arms: list[str], seeds: int, steps: int | None, command: str) -> None:
    results = load_results(envs, arms, seeds, steps)
    rows = [
        "| env | arm | seeds | final success (mean ± std) | env steps to 0.8 (median, never = ∞; reached) "
        "| to 0.8 no later than sac_her (paired seeds) | train s / run |"
    ]
    rows.append("|---|---|---:|---:|---:|---:|---:|")
    curves = []
    for env_id in envs:
        for arm in arms:
            runs = [results[env_id, arm, s] for s in range(seeds) if (env_id, arm, s) in results]
            if not runs:
                continue
            finals = np.array([r["final"] for r in runs])
            # the median over all seeds, a seed that never gets there at infinity: over only the seeds that got
            # there it flatters an arm that fails on the others (3 of 5 seeds at 10k would read 10k)
            to_level = [steps_or_never(r["curve"]) for r in runs]
            reached = sum(math.isfinite(step) for step in to_level)
            median = float(np.median(to_level))
            to_08 = f"{'never' if math.isinf(median) else f'{median:,.0f}'} ({reached}/{len(runs)})"
            seconds = np.mean([r["train_seconds"] for r in runs])
            success = f"{finals.mean():.2f} ± {finals.std():.2f}"
            paired = no_later_than(env_id, arm, "sac_her", results) if arm != "sac_her" else "–"
            rows.append(f"| {env_id} | {arm} | {len(runs)} | {success} | {to_08} | {paired} | {seconds:.0f} |")
            for r in runs:
                points = " → ".join(f"{v:.2f}" for _, v in r["curve"])
                at = ", ".join(f"{step // 1000}k" for step, _ in r["curve"])
                curves.append(f"- {env_id}, {arm}, seed {r['seed']}: {points} (at {at})")
        if any(e == env_id for e, _, _ in results):
            plot_curves(env_id, arms, results)
    commits = sorted({r.get("commit", "not recorded") for r in results.values()})
    body = f"""
`{command}`

Code of the runs (commit of each run's checkout; runs made before commits were recorded say "not
recorded"): {", ".join(commits)}.

SB3 SAC defaults (`MultiInputPolicy`, gamma 0.99), sparse rewards (PointMaze with
`continuing_task=False`: the episode ends at the goal); arms as in the script's docstring. Final
success: deterministic, on the same evaluation episodes for every arm. Curves (mean, min-max band):
`benchmarks/goal-envs/curves_<env>.png`; `V(ag, g)` maps of the progress arms:
`benchmarks/goal-envs/<env>/<arm>/seed<k>/value_map.png`.

{chr(10).join(rows)}

Learning curves (success at the evaluation points):

{chr(10).join(curves)}
"""
    write_report("goal_envs.md", "Sparse goal envs: SAC, HER and the ProgressRewardWrapper", body)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--envs", nargs="+", default=list(ENV_STEPS))
    parser.add_argument("--arms", nargs="+", default=list(ARMS), choices=ARMS + VARIANT_ARMS)
    parser.add_argument("--seeds", type=int, default=5)
    parser.add_argument("--steps", type=int, default=None, help="env steps per run (default: per env, ENV_STEPS)")
    parser.add_argument("--curve-points", type=int, default=10)
    parser.add_argument("--eval-episodes", type=int, default=30)
    parser.add_argument("--jobs", type=int, default=1)
    parser.add_argument("--report-only", action="store_true")
    args = parser.parse_args()
    command = "python benchmarks/bench_goal_envs.py " + " ".join(
        f"--{k.replace('_', '-')} {' '.join(map(str, v)) if isinstance(v, list) else v}"
        for k, v in vars(args).items()
        if v not in (None, False) and k not in ("jobs", "report_only")
    )
    if not args.report_only:
        done = load_results(args.envs, args.arms, args.seeds, args.steps)
        jobs = [
            (env_id, arm, seed, args.steps or ENV_STEPS[env_id], args.curve_points, args.eval_episodes)
            for env_id in args.envs
            for seed in range(args.seeds)
            for arm in args.arms
            if (env_id, arm, seed) not in done
        ]
        # a SIGTERM (kill, pkill) leaves through the pool's context manager, which terminates its workers
        signal.signal(signal.SIGTERM, lambda signum, frame: sys.exit(128 + signum))
        with multiprocessing.get_context("spawn").Pool(args.jobs) as pool:
            for _ in pool.imap_unordered(_run, jobs):
                pass
    report(args.envs, args.arms, args.seeds, args.steps, command)


if __name__ == "__main__":
    main()
