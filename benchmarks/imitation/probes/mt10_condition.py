# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""How the task conditions the reference MLP on MT10 (held + relative demos), per-task state statistics.

    python benchmarks/imitation/probes/mt10_condition.py MODE STEPS [SEED]
MODE: concat (one-hot appended to the input), film (one-hot -> per-layer scale and shift of both
hidden layers), first (one first-layer weight matrix per task). Evaluates reach-v3 on its 50 starts
and push / pick-place / peg-insert-side on 20 each.
"""
import sys, time, numpy as np, torch as th, gymnasium as gym
from torch import nn
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
import pfrl_gym  # noqa
from pfrl_gym.data import load_demos
from pfrl_gym.envs.metaworld import MT10_TASKS
from pfrl_gym.wrappers import ActionChunkWrapper
from pfrl_gym.wrappers.success import read_success
from reference_bc import _chunks
mode, steps = sys.argv[1], int(sys.argv[2]); seed = int(sys.argv[3]) if len(sys.argv) > 3 else 0
th.set_num_threads(1); th.manual_seed(seed); rng = np.random.default_rng(seed)
demos = load_demos("benchmarks/.cache/imitation/demos/pfrl_gym-MetaWorld-MT10-v3_100x0.3_hold100_rel")
tasks = list(MT10_TASKS)
obs = np.concatenate([t.observations[:-1] for t in demos]).astype(np.float32)
tgt = np.concatenate([_chunks(t, 5) for t in demos]).astype(np.float32)
tid = np.concatenate([[tasks.index(t.task)] * len(t.actions) for t in demos])
loc = np.stack([obs[tid == k].mean(0) for k in range(10)]); scale = np.stack([obs[tid == k].std(0) + 1e-3 for k in range(10)])
X = th.as_tensor((obs - loc[tid]) / scale[tid]); Y = th.as_tensor(tgt); T = th.as_tensor(tid)
D, out, W = X.shape[1], Y.shape[1], 512

class Net(nn.Module):
    def __init__(self):
        super().__init__()
        first_in = D + (10 if mode == "concat" else 0)
        self.l1 = nn.Linear(first_in, W) if mode != "first" else None
        self.w1 = nn.Parameter(th.randn(10, D, W) / D ** 0.5) if mode == "first" else None
        self.b1 = nn.Parameter(th.zeros(10, W)) if mode == "first" else None
        self.l2 = nn.Linear(W, W); self.l3 = nn.Linear(W, out)
        self.film = nn.Embedding(10, 4 * W) if mode == "film" else None
        if self.film is not None:
            nn.init.zeros_(self.film.weight)
    def forward(self, x, t):
        if mode == "concat":
            h = self.l1(th.cat([x, nn.functional.one_hot(t, 10).float()], 1))
        elif mode == "first":
            h = th.einsum("nd,ndw->nw", x, self.w1[t]) + self.b1[t]
        else:
            h = self.l1(x)
        if self.film is not None:
            g1, b1, g2, b2 = self.film(t).chunk(4, dim=1)
            h = h * (1 + g1) + b1
        h = th.relu(h)
        h = self.l2(h)
        if self.film is not None:
            h = h * (1 + g2) + b2
        return self.l3(th.relu(h))

net = Net(); opt = th.optim.Adam(net.parameters(), lr=1e-3); t0 = time.time()
for _ in range(steps):
    i = th.as_tensor(rng.integers(0, len(X), 256))
    loss = ((net(X[i], T[i]) - Y[i]) ** 2).mean()
    opt.zero_grad(); loss.backward(); opt.step()
train_s = time.time() - t0
env = ActionChunkWrapper(gym.make("pfrl_gym/MetaWorld-MT10-v3", relative_positions=True), 5)
res = {}; reach_paths = []
for task in ["reach-v3", "push-v3", "pick-place-v3", "peg-insert-side-v3"]:
    k = tasks.index(task); succ = []
    for v in range(50 if task == "reach-v3" else 20):
        o, _ = env.reset(seed=k + 10 * v); done = False; s = False
        path = [o[:39].copy()]
        while not done:
            with th.no_grad():
                a = net(th.as_tensor(((o - loc[k]) / scale[k])[None].astype(np.float32)), th.tensor([k]))[0].numpy()
            o, r, te, tr, info = env.step(np.clip(a, -1, 1)); s = s or read_success(info); done = te or tr
            path.append(o[:39].copy())
        succ.append(s)
        if task == "reach-v3":
            p = np.stack(path); reach_paths.append((s, p))
    res[task] = float(np.mean(succ))
print(mode, steps, seed, res, f"train {train_s:.0f} s", flush=True)
if "--diag" in sys.argv:  # reach failures: hand (obs 0:3) to goal (obs 36:39) and to the puck (obs 4:7), metres
    for s, p in reach_paths:
        if not s:
            to_goal = np.linalg.norm(p[:, 0:3] - p[:, 36:39], axis=1); to_puck = np.linalg.norm(p[:, 0:3] - p[:, 4:7], axis=1)
            print(f"  fail: hand-goal start {to_goal[0]:.3f} min {to_goal.min():.3f} end {to_goal[-1]:.3f}; hand-puck start {to_puck[0]:.3f} end {to_puck[-1]:.3f}")
