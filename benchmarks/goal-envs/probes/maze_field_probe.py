"""Probe (issue #20): does a random-goal TD term order the field's V by maze distance?

Data: 60 episodes of 300 steps of smoothed random actions in PointMaze_UMaze-v3 (each stored as a
hindsight success, as ProgressRewardWrapper stores a goal env's episode). Fields: the wrapper's goal-env
field ("default": td + step + sub, success_targets "upper", hidden 256); "rand": the same plus an
expectile TD term toward goals drawn uniformly over all stored rows, from any trajectory (HILP / QRL
style, so values can stitch across episodes); "rand09": that with expectile 0.9. Metric: the maze cut
into 63 sub-cells (3 x 3 per free cell); for every sub-cell as goal, Spearman of -V(x, g) over all
sub-cells against their breadth-first (geodesic) distance to it, averaged over goals; "mean max -V"
is the mean over goals of the largest -V (the field's scale).

Run: ``python benchmarks/goal-envs/probes/maze_field_probe.py > benchmarks/goal-envs/probes/maze_field_probe.log``
(one process, 2-core machine shared with two benchmark suites; the seconds are not comparable).
"""

import collections
import sys
import time

import gymnasium as gym
import gymnasium_robotics
import numpy as np
import torch
from scipy.stats import spearmanr

from pfrl_gym.progress.field import ProgressField
from pfrl_gym.progress.losses import expectile_td_loss

torch.set_num_threads(1)
gym.register_envs(gymnasium_robotics)


def collect(n_eps=60, length=300, seed=0):
    env = gym.make("PointMaze_UMaze-v3", continuing_task=False, max_episode_steps=length)
    rng = np.random.default_rng(seed)
    trajs = []
    for e in range(n_eps):
        obs, _ = env.reset(seed=seed * 1000 + e)
        ags = [obs["achieved_goal"].copy()]
        a = rng.uniform(-1, 1, 2)
        for _ in range(length):
            a = np.clip(0.8 * a + 0.6 * rng.normal(size=2), -1, 1)
            obs, _, _, trunc, _ = env.step(a)
            ags.append(obs["achieved_goal"].copy())
            if trunc:
                break
        trajs.append(np.array(ags, np.float32))
    return env, trajs


def cells(env, k=3):
    maze = env.unwrapped.maze
    size = maze.maze_size_scaling
    free = [(r, c) for r, row in enumerate(maze.maze_map) for c, v in enumerate(row) if v != 1]
    sub = [(r * k + i, c * k + j) for r, c in free for i in range(k) for j in range(k)]
    subset = set(sub)
    xy = {}
    for R, C in sub:
        center = maze.cell_rowcol_to_xy(np.array([R // k, C // k]))
        off = ((np.array([R % k, C % k]) + 0.5) / k - 0.5) * size
        xy[(R, C)] = center + np.array([off[1], -off[0]])  # col -> +x, row -> -y

    def bfs(src):
        d = {src: 0}
        q = collections.deque([src])
        while q:
            r, c = q.popleft()
            for nb in ((r + 1, c), (r - 1, c), (r, c + 1), (r, c - 1)):
                if nb in subset and nb not in d:
                    d[nb] = d[(r, c)] + 1
                    q.append(nb)
        return d

    return sub, xy, {rc: bfs(rc) for rc in sub}


def score(field, free, xy, dist, unit=1):
    """Mean Spearman of -V against the geodesic distance over goals, and the mean largest -V (times ``unit``)."""
    rhos, scale = [], []
    pts = np.array([xy[rc] for rc in free], np.float32)
    for g in free:
        v = unit * field.value(pts, np.array(xy[g], np.float32), target=True)
        d = np.array([dist[g][rc] for rc in free])
        rhos.append(spearmanr(-v, d).correlation)
        scale.append(-v.min())
    return float(np.nanmean(rhos)), float(np.mean(scale))


class RandomGoalField(ProgressField):
    """Adds ``rand_weight`` x expectile TD (``rand_expectile``) toward goals drawn uniformly over all stored rows."""

    rand_weight = 1.0
    rand_expectile = 0.7

    def _loss(self, batch, h_t, h_next, h_u, h_goals, goals, *stitch):
        loss, metrics, target_goals = super()._loss(batch, h_t, h_next, h_u, h_goals, goals, *stitch)
        rand_g = self.buffer.sample_rows(len(h_t), self.rng)
        h_r = self._features(self.buffer.observations[rand_g], None)
        value = self.head.score(self.head.embed(h_t), self.head.embed(h_r))
        with torch.no_grad():
            target_next = self.target_head.score(self.target_head.embed(h_next), self.target_head.embed(h_r))
        reached = torch.as_tensor(batch.t_next == rand_g)
        loss = loss + self.rand_weight * expectile_td_loss(value, target_next, reached, self.rand_expectile)
        return loss, metrics, target_goals


def make(kind):
    kw = dict(feature_dim=2, hidden_dim=256, losses=("td", "step", "sub"), success_targets="upper", observation_dim=2)
    if kind == "default":
        return ProgressField(**kw)
    field = RandomGoalField(**kw)
    field.rand_expectile = {"rand": 0.7, "rand09": 0.9}[kind]
    return field


if __name__ == "__main__":
    env, trajs = collect()
    free, xy, dist = cells(env)
    print("episodes", len(trajs), "steps", sum(len(t) for t in trajs), "free cells", len(free), flush=True)
    for kind in sys.argv[1:] or ["default", "rand", "rand09"]:
        f = make(kind)
        for tr in trajs:
            f.add_trajectory(tr, True)
        t0 = time.time()
        done = 0
        for checkpoint in (1000, 3000, 6000):
            while done < checkpoint:
                f.update()
                done += 1
            rho, sc = score(f, free, xy, dist)
            elapsed = time.time() - t0
            print(f"{kind} {checkpoint} updates: spearman {rho:.3f}, mean max -V {sc:.1f}, {elapsed:.0f}s", flush=True)
