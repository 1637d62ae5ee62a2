# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
import sys, numpy as np, torch as th, gymnasium as gym
from torch import nn
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
import pfrl_gym  # noqa
from pfrl_gym.data import load_demos
from pfrl_gym.envs.metaworld import MT10_TASKS
from pfrl_gym.wrappers import ActionChunkWrapper
from pfrl_gym.wrappers.success import read_success
from reference_bc import _chunks
th.set_num_threads(1); th.manual_seed(0); rng = np.random.default_rng(0)
mode = sys.argv[1]; steps = int(sys.argv[2])
demos = load_demos("benchmarks/.cache/imitation/demos/pfrl_gym-MetaWorld-MT10-v3_100x0.3_hold100_rel")
tasks = list(MT10_TASKS)
obs = np.concatenate([t.observations[:-1] for t in demos]).astype(np.float32)
tgt = np.concatenate([_chunks(t, 5) for t in demos]).astype(np.float32)
tid = np.concatenate([[tasks.index(t.task)] * len(t.actions) for t in demos])
mean, std = obs.mean(0), obs.std(0) + 1e-6
X = th.as_tensor((obs - mean) / std); Y = th.as_tensor(tgt); T = th.as_tensor(tid)
out = Y.shape[1]
onehot_scale = 5.0 if mode == "onehot5" else 1.0
inp = X.shape[1] + 10
trunk = nn.Sequential(nn.Linear(inp, 512), nn.ReLU(), nn.Linear(512, 512), nn.ReLU())
head = nn.Linear(512, out * (10 if mode == "heads" else 1))
params = list(trunk.parameters()) + list(head.parameters())
opt = th.optim.Adam(params, lr=1e-3)
def fwd(x, t):
    oh = nn.functional.one_hot(t, 10).float() * onehot_scale
    y = head(trunk(th.cat([x, oh], 1)))
    if mode == "heads":
        y = y.view(len(x), 10, out)[th.arange(len(x)), t]
    return y
for _ in range(steps):
    i = th.as_tensor(rng.integers(0, len(X), 256))
    loss = ((fwd(X[i], T[i]) - Y[i]) ** 2).mean()
    opt.zero_grad(); loss.backward(); opt.step()
env = ActionChunkWrapper(gym.make("pfrl_gym/MetaWorld-MT10-v3", relative_positions=True), 5)
res = {}
for task in ["reach-v3", "push-v3", "pick-place-v3", "peg-insert-side-v3"]:
    k = tasks.index(task); succ = []
    for v in range(50 if task == "reach-v3" else 20):
        o, _ = env.reset(seed=k + 10 * v); done = False; s = False
        while not done:
            with th.no_grad():
                a = fwd(th.as_tensor(((o - mean) / std)[None].astype(np.float32)), th.tensor([k]))[0].numpy()
            o, r, te, tr, info = env.step(np.clip(a, -1, 1)); s = s or read_success(info); done = te or tr
        succ.append(s)
    res[task] = np.mean(succ)
print(mode, steps, res, flush=True)
