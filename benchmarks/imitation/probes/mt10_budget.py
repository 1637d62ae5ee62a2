# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""The library's BC on MT10 (held + relative demos), all 500 starts evaluated as training goes on.

    python benchmarks/imitation/probes/mt10_budget.py NAME SEED STAGES KEY=VALUE ...
e.g. `... taskinput 0 2500,5000,10000 policy_kwargs.per_task_statistics=true policy_kwargs.task_input_layers=10`
(mt10_library.py evaluates reach-v3 only; this one asks what a shorter budget costs the other nine tasks.)
"""
import json, sys, time
from pathlib import Path
import numpy as np, torch as th, yaml
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
import bench_imitation as bi
from pfrl_gym.envs.metaworld import MT10_TASKS
from pfrl_gym.zoo.algos import get_algo
from pfrl_gym.zoo.evaluation import evaluate
from pfrl_gym.zoo.runs import TrainOptions
from pfrl_gym.zoo.train import env_setup, train

th.set_num_threads(1)
name, seed, stages = sys.argv[1], int(sys.argv[2]), [int(s) for s in sys.argv[3].split(",")]
hyper = {"n_timesteps": stages[0]}
for kv in sys.argv[4:]:
    k, v = kv.split("=", 1)
    v = yaml.safe_load(v)
    if "." in k:
        a, b = k.split(".", 1); hyper.setdefault(a, {})[b] = v
    else:
        hyper[k] = v
dataset = bi.GROUPS["mt10hold"][0]
path = bi.collect(dataset)
hyper["env_kwargs"] = dataset.env_kwargs
if "policy_kwargs" in hyper:
    hyper["policy_kwargs"] = {"trunk": "mlp", "mlp_hidden": [512, 512], **hyper["policy_kwargs"]}
options = TrainOptions(algo="bc", env_id=dataset.env_id, log_folder=f"/tmp/q/mt10budget/{name}-{seed}", seed=seed,
                       eval_freq=-1, hyperparams=hyper, dataset=path, progress=False, verbose=0)
t0 = time.perf_counter()
result = train(options)
model = result.model
env = env_setup(get_algo("bc"), dataset.env_id, result.run.config).make()
seeds = list(range(500))  # every (task, variation) start once, as bench_imitation evaluates MT10
done = stages[0]
for target in stages:
    if target > done:
        model.learn(target - done, reset_num_timesteps=False); done = target
    r = evaluate(model, env, seeds, deterministic=True)
    per_task = {t.replace("-v3", ""): round(v, 2) for t, v in r.task_success_rates().items()}
    print(json.dumps({"name": name, "seed": seed, "steps": done, "mt10": r.success_rate, "per_task": per_task,
                      "seconds": round(time.perf_counter() - t0)}), flush=True)
