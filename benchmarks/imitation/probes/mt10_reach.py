# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
import sys, numpy as np, torch as th, gymnasium as gym
sys.path.insert(0, str(__import__("pathlib").Path(__file__).resolve().parents[2]))
import pfrl_gym  # noqa
from pfrl_gym.data import load_demos
from pfrl_gym.envs.metaworld import MT10_TASKS
from reference_bc import train_reference, evaluate_reference
from dataclasses import replace
th.set_num_threads(1)
demos = load_demos("benchmarks/.cache/imitation/demos/pfrl_gym-MetaWorld-MT10-v3_100x0.3_hold100_rel")
ri = list(MT10_TASKS).index("reach-v3")
seeds = [ri + 10 * v for v in range(50)]
mode = sys.argv[1]
steps = int(sys.argv[2]) if len(sys.argv) > 2 else 5000
if mode == "reach_only":
    ds = [t for t in demos if t.task == "reach-v3"]
    print(len(ds), [len(t.actions) for t in ds])
    pol = train_reference(ds, 5, steps, 0)
elif mode == "pertask_norm":
    # standardise each task's observations with its own statistics (done outside the learner: shift/scale per task)
    stats = {}
    for task in set(t.task for t in demos):
        o = np.concatenate([t.observations for t in demos if t.task == task])
        stats[task] = (o.mean(0), o.std(0) + 1e-3)
    ds = [replace(t, observations=(t.observations - stats[t.task][0]) / stats[t.task][1]) for t in demos]
    pol = train_reference(ds, 5, steps, 0)
    m, s = stats["reach-v3"]
    pol.mean = pol.mean * s + m; pol.std = pol.std * s  # fold reach's own statistics into the policy's input transform
else:
    pol = train_reference(demos, 5, steps, 0)
succ, tasks = evaluate_reference(pol, "pfrl_gym/MetaWorld-MT10-v3", seeds, {"relative_positions": True})
print(mode, steps, set(tasks), succ.mean())
