# ruff: noqa  (hand-run probe scripts, kept as they were run; see README.md)
"""mt10_budget.py with the task input layers made independent: task k's first layer on the state is its
own matrix (random start, nn.Linear's scale) instead of the shared ``W + dW_k`` (``dW_k`` from zero); the
shared first layer keeps only its instruction-embedding columns and bias. This is how the reference
learner's per-task first layer (mt10_condition.py, reach 0.92 / 0.88 / 0.86) is built; everything else
(Gaussian NLL, AdamW 3e-4, batches per episode) stays the library's.

    python benchmarks/imitation/probes/mt10_independent.py NAME SEED STAGES KEY=VALUE ...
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

import math
import torch.nn.functional as F
from pfrl_gym.algos import trunks

_init = trunks.MlpTrunk.__init__


def _independent_init(self, layout, embed_dim, hidden_sizes, task_input_layers=0):
    _init(self, layout, embed_dim, hidden_sizes, task_input_layers)
    if self.task_input is not None:
        bound = 1.0 / math.sqrt(self.net[0].in_features)
        with th.no_grad():
            self.task_input.uniform_(-bound, bound)


def _independent_forward(self, state, context, task=None):
    inputs = [state]
    if self.context is not None and context is not None:
        inputs.append(self.context.pooled(context))
    x = th.cat(inputs, dim=1)
    if self.task_input is None or task is None:
        return self.net(x)
    first, d = self.net[0], state.shape[1]
    shared = F.linear(x[:, d:], first.weight[:, d:], first.bias)
    return self.net[1:](shared + self._task_input(state, task))


trunks.MlpTrunk.__init__ = _independent_init
trunks.MlpTrunk.forward = _independent_forward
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
options = TrainOptions(algo="bc", env_id=dataset.env_id, log_folder=f"/tmp/q/mt10indep/{name}-{seed}", seed=seed,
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
