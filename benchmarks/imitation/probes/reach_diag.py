# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
import sys, time, os
import numpy as np, torch as th, gymnasium as gym
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
import pfrl_gym  # noqa
from pfrl_gym.data import load_demos
from pfrl_gym.wrappers import ActionChunkWrapper
from pfrl_gym.wrappers.success import read_success
from reference_bc import train_reference
from dataclasses import replace
env_id = "pfrl_gym/MetaWorld-reach-v3"
demos = load_demos("benchmarks/.cache/probes/demos_reach_10")
print("demo lengths", [len(t.actions) for t in demos])
def rel(o):
    o = np.asarray(o, dtype=np.float32)
    return np.concatenate([o, o[..., 36:39] - o[..., 0:3]], axis=-1)
th.set_num_threads(1)
trajs = [replace(t, observations=rel(t.observations)) for t in demos]
pol = train_reference(trajs, 5, 5000, 0)
env = ActionChunkWrapper(gym.make(env_id), 5)
base = env.unwrapped._env
for seed in range(20):
    o, _ = env.reset(seed=seed)
    done = False; s = False; dmin = 9; steps = 0
    while not done:
        a = np.clip(pol.act(rel(o), pol.tasks[0]), -1, 1)
        o, r, te, tr, info = env.step(a)
        steps += 1
        d = np.linalg.norm(base.tcp_center - base._target_pos); dmin = min(dmin, d)
        s = s or read_success(info); done = te or tr
    print(seed, s, "chunks", steps, "min tcp-goal %.3f" % dmin, "hand-goal", np.round(o[36:39] - o[0:3], 3), "tcp-hand", np.round(base.tcp_center - o[0:3], 3))
