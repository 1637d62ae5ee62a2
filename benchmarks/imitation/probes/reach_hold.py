# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""Probe: reach-v3 demos continued `hold` steps past their success (the reference learner, raw vs relative inputs).

Run reach_rel.py first (it collects the plain demos).  python benchmarks/imitation/probes/reach_hold.py 100
"""
import sys, time, os
import numpy as np, torch as th, gymnasium as gym
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
import pfrl_gym  # noqa
from pfrl_gym.data import load_demos, collect_demos
from pfrl_gym.wrappers import ActionChunkWrapper
from pfrl_gym.wrappers.success import read_success
from reference_bc import train_reference
from dataclasses import replace
env_id = "pfrl_gym/MetaWorld-reach-v3"
hold = int(sys.argv[1])
path = "benchmarks/.cache/probes/demos_reach_10_full"
if not os.path.exists(path + "/data"):
    collect_demos(env_id, 10, 0.3, seed=1000, path=path, overwrite=True, env_kwargs={"terminate_on_success": False})
full = load_demos(path)
print("demo lengths", [len(t.actions) for t in full], [t.success for t in full])
def rel(o):
    o = np.asarray(o, dtype=np.float32)
    return np.concatenate([o, o[..., 36:39] - o[..., 0:3]], axis=-1)
th.set_num_threads(1)
base_demos = load_demos("benchmarks/.cache/probes/demos_reach_10")
def trunc(t, n):
    kw = {}
    for f in ("observations",):
        kw[f] = t.observations[: n + 1]
    kw["actions"] = t.actions[:n]

    return replace(t, **kw)
trajs = [trunc(t, min(len(s.actions) + hold, len(t.actions))) for s, t in zip(base_demos, full)]
for mode in ["raw", "rel"]:
    tr_ = trajs if mode == "raw" else [replace(t, observations=rel(t.observations)) for t in trajs]
    pol = train_reference(tr_, 5, 5000, 0)
    env = ActionChunkWrapper(gym.make(env_id), 5)
    succ = []
    for seed in range(50):
        o, _ = env.reset(seed=seed)
        done = False; s = False
        while not done:
            x = o if mode == "raw" else rel(o)
            a = np.clip(pol.act(np.asarray(x, np.float32), pol.tasks[0]), -1, 1)
            o, r, te, tr, info = env.step(a)
            s = s or read_success(info); done = te or tr
        succ.append(s)
    print("hold", hold, mode, "success", np.mean(succ), flush=True)
