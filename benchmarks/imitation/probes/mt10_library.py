# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""The library's BC on MT10 (held + relative demos), reach-v3's 50 starts evaluated as training goes on.

    python benchmarks/imitation/probes/mt10_library.py NAME STAGES KEY=VALUE ...
e.g. `... pertask 2500,5000,10000 policy_kwargs.per_task_statistics=true learning_rate=1e-3`
(set-up and stages shared with mt10_budget.py in _mt10_bc.py since session 28; the same runs)
"""
import json, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _mt10_bc import staged_bc
from pfrl_gym.envs.metaworld import MT10_TASKS

name, stages = sys.argv[1], [int(s) for s in sys.argv[2].split(",")]
ri = list(MT10_TASKS).index("reach-v3")
seeds = [ri + 10 * v for v in range(50)]
for done, r, seconds in staged_bc(f"/tmp/q/mt10lib/{name}", 0, stages, sys.argv[3:], seeds):
    print(json.dumps({"name": name, "steps": done, "reach": r.success_rate, "seconds": round(seconds)}), flush=True)
