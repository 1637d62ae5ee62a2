"""Probe (issue #16): do failed rollouts stall, and is A_prog's noise on failures where they stall?

    python benchmarks/probes/failure_hover.py [--variant prototype-diag] [--iterations 2]

Loads the final PF-GRPO policy and field of each task of an online-guards pilot variant, collects
fresh iterations (reset seeds the run never used), and for every chunk measures how far the hand
moved (the first 3 numbers of the Meta-World state, metres) and the chunk's A_prog
(eq. progress_advantage; goal: own terminal for successes, the task prototype for failures), and the
failures' values toward their OWN terminal (what the field was trained on: eq. pf_step says
V_bar(o_t, o_T) = -(T - t) there). Prints per task: the share
of failure chunks where the hand moved < 5 mm, A_prog's std on those chunks and on the others, and
how far the field's own-terminal values of failures are from -(T - t) in both kinds of chunk.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))
from bench_progress_signal import FRESH_ITERATION, final_model, own_terminal_errors  # noqa: E402

from pfrl_gym.algos.pf_grpo import PFGRPO  # noqa: E402
from pfrl_gym.data import Trajectory  # noqa: E402
from pfrl_gym.progress import advantages_from_values  # noqa: E402

STALL_M = 0.005


def spread(values: np.ndarray) -> str:
    return f"{values.mean():+.2f} ± {values.std():.2f}" if len(values) else "–"


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--variant", default="prototype-diag")
    parser.add_argument("--iterations", type=int, default=2)
    args = parser.parse_args()
    torch.set_num_threads(1)
    runs = Path(__file__).resolve().parents[1] / "online-guards" / args.variant / "runs"
    for task_dir in sorted(runs.iterdir()):
        model = PFGRPO.load(final_model(args.variant, task_dir), device="cpu")
        field = model.progress_field
        state_dim = model.observation_space["state"].shape[0]  # the flat vector ends with the state
        hand = slice(-state_dim, -state_dim + 3)
        episodes = [
            e
            for k in range(args.iterations)
            for e in model.group_env.collect_episodes(model._act, FRESH_ITERATION + k)[0]
        ]
        scored = [Trajectory(e.features, e.success, e.task) for e in episodes]
        values = field.trajectory_values(scored)
        progress = advantages_from_values(values, [e.num_steps for e in episodes], stride=1)
        rows = {True: {"stall": [], "move": []}, False: {"stall": [], "move": []}}
        own_err = {"stall": [], "move": []}
        for e, a in zip(episodes, progress, strict=True):
            moved = np.linalg.norm(np.diff(e.observations[:, hand], axis=0), axis=1)  # (T,)
            stall = moved < STALL_M
            rows[e.success]["stall"].append(a[stall])
            rows[e.success]["move"].append(a[~stall])
            if not e.success:
                err = own_terminal_errors(field, e)[:-1]  # per chunk start; the terminal's own error is 0
                own_err["stall"].append(err[stall])
                own_err["move"].append(err[~stall])
        name = task_dir.name.split("-", 2)[2]
        rate = np.mean([e.success for e in episodes])
        print(f"== {name}: {len(episodes)} rollouts, success {rate:.2f}")
        for success in (True, False):
            stall, move = (np.concatenate(rows[success][k] or [np.zeros(0)]) for k in ("stall", "move"))
            share = len(stall) / max(len(stall) + len(move), 1)
            label = "successes" if success else "failures"
            print(
                f"  {label}: chunks {len(stall) + len(move)}, stalled share {share:.2f}; "
                f"A_prog stalled {spread(stall)}, moving {spread(move)}"
            )
        for kind in ("stall", "move"):
            err = np.concatenate(own_err[kind]) if own_err[kind] else np.zeros(0)
            print(
                f"  failures' own-terminal calibration error ({kind}): {err.mean() if len(err) else np.nan:.1f} chunks"
            )


if __name__ == "__main__":
    main()
