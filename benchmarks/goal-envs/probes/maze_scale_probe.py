"""Probe (issue #20): how fast does the wrapper's field reach the maze's distance scale, and what speeds it up?

Same data and metric as ``maze_field_probe.py`` (60 smoothed random-action episodes of UMaze, stored as
hindsight successes; 63 sub-cells, Spearman of -V against the breadth-first distance, averaged over every
sub-cell as goal), plus two references: the Spearman that plain Euclidean distance gets, and the scale of
the geodesic distance in env steps. ``scale`` is the mean over goals of the largest -V in env steps (a
field with ``chunk_size`` H counts chunks: its values are multiplied by H).

Fields (all the wrapper's goal-env field: td + step + sub, ``success_targets`` "upper", hidden 256):
``default`` (target rate 0.005, H 1); ``tau02`` / ``tau05`` (target rate 0.02 / 0.05); ``chunk4`` / ``chunk8``
(TD across 4 / 8 steps: ``t+ = t + H``, counts in chunks); ``tau05rand``: ``tau05`` plus
the field's ``"stitch"`` term (expectile TD toward goals drawn from any stored episode; run 2 of the log
used ``maze_field_probe.RandomGoalField``, the same term and draws, before the library had it), the
wrapper's goal-env field today; ``tau20rand`` / ``tau50rand``: the same at target rate 0.2 / 0.5.

Data (first argument, default ``long``): ``long`` is ``maze_field_probe``'s 60 episodes of 300 steps;
``short`` is 360 episodes of 50 steps from the env's random starts, the same 18k steps in pieces
shorter than the maze (so distances beyond 50 steps can only come from stitching across episodes).

Run (from this folder): ``python maze_scale_probe.py [long|short] [--quick] [variants] > maze_scale_probe.log``
(``--quick``: score at 500 / 1000 / 2000 updates instead of 1000 / 3000 / 6000).
"""

import sys
import time

import numpy as np
import torch
from maze_field_probe import cells, collect, score
from scipy.stats import spearmanr

from pfrl_gym.progress.field import ProgressField

torch.set_num_threads(1)
STEPS_PER_SUBCELL = 7  # the point reaches about 20 steps per metre at full speed; a sub-cell is 1/3 m

VARIANTS = {
    "default": {},
    "tau02": {"target_tau": 0.02},
    "tau05": {"target_tau": 0.05},
    "chunk4": {"chunk_size": 4},
    "chunk8": {"chunk_size": 8},
    "tau05rand": {"target_tau": 0.05, "losses": ("td", "step", "sub", "stitch")},
    "tau20rand": {"target_tau": 0.2, "losses": ("td", "step", "sub", "stitch")},
    "tau50rand": {"target_tau": 0.5, "losses": ("td", "step", "sub", "stitch")},
}
CHECKPOINTS = (1000, 3000, 6000)  # updates at which a field is scored; ``--quick`` scores at 500 / 1000 / 2000
EPISODES = {"long": (60, 300), "short": (360, 50)}  # (episodes, steps): the same 18k steps


if __name__ == "__main__":
    data = sys.argv[1] if len(sys.argv) > 1 and sys.argv[1] in EPISODES else "long"
    checkpoints = (500, 1000, 2000) if "--quick" in sys.argv else CHECKPOINTS
    variants = [v for v in sys.argv[1:] if v not in EPISODES and v != "--quick"] or list(VARIANTS)
    env, trajs = collect(*EPISODES[data])
    print(f"data {data}: {len(trajs)} episodes, {sum(len(t) - 1 for t in trajs)} steps", flush=True)
    free, xy, dist = cells(env)
    pts = np.array([xy[rc] for rc in free])
    euclid = np.nanmean(
        [spearmanr(np.linalg.norm(pts - xy[g], axis=1), [dist[g][rc] for rc in free]).correlation for g in free]
    )
    geodesic_scale = np.mean([max(dist[g].values()) for g in free]) * STEPS_PER_SUBCELL
    print(f"euclidean distance: spearman {euclid:.3f}; geodesic scale about {geodesic_scale:.0f} env steps")
    for kind in variants:
        kwargs = dict(feature_dim=2, hidden_dim=256, losses=("td", "step", "sub"), success_targets="upper")
        kwargs.update(VARIANTS[kind])
        field = ProgressField(observation_dim=2, **kwargs)
        for trajectory in trajs:
            field.add_trajectory(trajectory, True)
        unit = kwargs.get("chunk_size", 1)
        start, done = time.time(), 0
        for checkpoint in checkpoints:
            while done < checkpoint:
                field.update()
                done += 1
            rho, scale = score(field, free, xy, dist, unit)
            seconds = time.time() - start
            print(f"{kind} {checkpoint} updates: spearman {rho:.3f}, scale {scale:.0f} steps, {seconds:.0f}s")
