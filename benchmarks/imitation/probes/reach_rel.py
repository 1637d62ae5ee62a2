# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""Probe: does a goal-minus-hand input lift reach-v3 BC from 10 demos? (reference learner)"""
import sys, time
import numpy as np, torch as th, gymnasium as gym
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
import pfrl_gym  # noqa
from pfrl_gym.data import collect_demos, load_demos
from pfrl_gym.wrappers import ActionChunkWrapper
from pfrl_gym.wrappers.success import read_success
from reference_bc import train_reference
from dataclasses import replace

task = sys.argv[1] if len(sys.argv) > 1 else "reach"
n = int(sys.argv[2]) if len(sys.argv) > 2 else 10
env_id = f"pfrl_gym/MetaWorld-{task}-v3"
path = f"benchmarks/.cache/probes/demos_{task}_{n}"
import os
if not os.path.exists(path + "/data"):
    collect_demos(env_id, n, 0.3, seed=1000, path=path, overwrite=True)
demos = load_demos(path)
print("demo success", np.mean([t.success for t in demos]))

def rel(o):
    o = np.asarray(o, dtype=np.float32)
    hand, obj, goal = o[..., 0:3], o[..., 4:7], o[..., 36:39]
    return np.concatenate([o, goal - hand, obj - hand, goal - obj], axis=-1)

th.set_num_threads(1)
for mode in ["raw", "rel"]:
    trajs = demos if mode == "raw" else [replace(t, observations=rel(t.observations)) for t in demos]
    t0 = time.time()
    pol = train_reference(trajs, 5, 5000, 0)
    env = ActionChunkWrapper(gym.make(env_id), 5)
    succ = []
    for seed in range(50):
        o, _ = env.reset(seed=seed)
        done = False; s = False
        while not done:
            x = o if mode == "raw" else rel(o)
            a = np.clip(pol.act(np.asarray(x, np.float32), pol.tasks[0]), env.action_space.low, env.action_space.high)
            o, r, te, tr, info = env.step(a)
            s = s or read_success(info); done = te or tr
        succ.append(s)
    print(task, n, mode, "success", np.mean(succ), "seconds", round(time.time() - t0))
