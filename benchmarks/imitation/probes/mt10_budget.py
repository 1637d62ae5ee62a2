# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""The library's BC on MT10 (held + relative demos), all 500 starts evaluated as training goes on.

    python benchmarks/imitation/probes/mt10_budget.py NAME SEED STAGES KEY=VALUE ...
e.g. `... taskinput 0 2500,5000,10000 policy_kwargs.per_task_statistics=true policy_kwargs.task_input_layers=10`
(mt10_library.py evaluates reach-v3 only; this one asks what a shorter budget costs the other nine tasks.)
"""
import json, sys
from pathlib import Path
sys.path.insert(0, str(Path(__file__).resolve().parent))
from _mt10_bc import staged_bc

name, seed, stages = sys.argv[1], int(sys.argv[2]), [int(s) for s in sys.argv[3].split(",")]
seeds = list(range(500))  # every (task, variation) start once, as bench_imitation evaluates MT10
for done, r, seconds in staged_bc(f"/tmp/q/mt10budget/{name}-{seed}", seed, stages, sys.argv[4:], seeds):
    per_task = {t.replace("-v3", ""): round(v, 2) for t, v in r.task_success_rates().items()}
    print(json.dumps({"name": name, "seed": seed, "steps": done, "mt10": r.success_rate, "per_task": per_task,
                      "seconds": round(seconds)}), flush=True)
