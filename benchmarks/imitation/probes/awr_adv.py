# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
import sys, glob, numpy as np, torch as th
import pfrl_gym
from pfrl_gym.algos.pf_awr import PFAWR
from pfrl_gym.data import load_demos
from pfrl_gym.algos.common import as_policy_trajectory
run = sys.argv[1]; demos = sys.argv[2]
zipf = glob.glob(run + "/*.zip")[0]
m = PFAWR.load(zipf, env=None)
f = m.progress_field
ts = [as_policy_trajectory(t, m.observation_space) for t in load_demos(demos)]
with th.no_grad():
    adv = f.advantages(ts, m.encoder)
for t, a in zip(ts, adv):
    w = np.minimum(np.exp(a / 1.5), 5)
    print("succ" if t.success else "FAIL", len(a), "A mean %.2f std %.2f  w mean %.2f std %.2f  w>2 %.2f w<0.5 %.2f" % (a.mean(), a.std(), w.mean(), w.std(), (w>2).mean(), (w<0.5).mean()))
