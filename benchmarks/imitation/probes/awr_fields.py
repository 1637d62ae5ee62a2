# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
# Per-chunk A_prog and eq. offline_awbc weights of two finished PF-AWR runs on the same demos (session 20):
#   python benchmarks/imitation/probes/awr_fields.py RUN_A RUN_B DEMOS [beta] [clip]
import sys, glob, numpy as np, torch as th
import pfrl_gym
from pfrl_gym.algos.pf_awr import PFAWR
from pfrl_gym.data import load_demos
from pfrl_gym.algos.common import as_policy_trajectory

beta = float(sys.argv[4]) if len(sys.argv) > 4 else 1.5
clip = float(sys.argv[5]) if len(sys.argv) > 5 else 5.0


def weights(run):
    m = PFAWR.load(glob.glob(run + "/*.zip")[0], env=None)
    ts = [as_policy_trajectory(t, m.observation_space) for t in load_demos(sys.argv[3])]
    with th.no_grad():
        adv = m.progress_field.advantages(ts, m.encoder)
    return ts, [np.minimum(np.exp(a / beta), clip) for a in adv]


ts, wa = weights(sys.argv[1])
_, wb = weights(sys.argv[2])
print("demo  steps  mean w A / B   std w A / B   corr(w A, w B)   w<0.5 A / B")
for i, (t, a, b) in enumerate(zip(ts, wa, wb)):
    corr = np.corrcoef(a, b)[0, 1] if a.std() > 0 and b.std() > 0 else float("nan")
    print(
        f"{i:4d} {'succ' if t.success else 'FAIL'} {len(a):4d}  {a.mean():.2f} / {b.mean():.2f}   "
        f"{a.std():.2f} / {b.std():.2f}   {corr:+.2f}   {(a < 0.5).mean():.2f} / {(b < 0.5).mean():.2f}"
    )
for label, keep in (("successes", True), ("failures", False)):
    a = np.concatenate([w for t, w in zip(ts, wa) if t.success == keep] or [np.zeros(0)])
    b = np.concatenate([w for t, w in zip(ts, wb) if t.success == keep] or [np.zeros(0)])
    if len(a):
        print(f"{label}: mean w {a.mean():.2f} / {b.mean():.2f}, std {a.std():.2f} / {b.std():.2f}, corr {np.corrcoef(a, b)[0, 1]:+.2f}")
