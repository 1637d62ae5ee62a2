# ruff: noqa  (hand-run probe scripts; see README.md)
"""What the MT10 BC probes share: the library's BC on bench_imitation's MT10 held + relative demos (group
``mt10hold``), trained to the first stage, then evaluated after each stage as training goes on.

``assignments`` are ``KEY=VALUE`` strings over the zoo config (a value is YAML; ``a.b=V`` sets key ``b`` of
``a``); a given ``policy_kwargs`` keeps the zoo's MLP trunk of 512 x 512.
"""
import sys, time
from pathlib import Path
from typing import Iterator, Sequence
import torch as th, yaml
sys.path.insert(0, str(Path(__file__).resolve().parents[2]))
import bench_imitation as bi
from pfrl_gym.zoo.algos import get_algo
from pfrl_gym.zoo.evaluation import EvalResult, evaluate
from pfrl_gym.zoo.runs import TrainOptions
from pfrl_gym.zoo.train import env_setup, train


def staged_bc(log_folder: str, seed: int, stages: Sequence[int], assignments: Sequence[str],
              eval_seeds: Sequence[int]) -> Iterator[tuple[int, EvalResult, float]]:
    """Yield (steps trained, deterministic evaluation on ``eval_seeds``, seconds since the start) per stage."""
    th.set_num_threads(1)
    hyper = {"n_timesteps": stages[0]}
    for kv in assignments:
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
    options = TrainOptions(algo="bc", env_id=dataset.env_id, log_folder=log_folder, seed=seed,
                           eval_freq=-1, hyperparams=hyper, dataset=path, progress=False, verbose=0)
    t0 = time.perf_counter()
    result = train(options)
    model = result.model
    env = env_setup(get_algo("bc"), dataset.env_id, result.run.config).make()
    done = stages[0]
    for target in stages:
        if target > done:
            model.learn(target - done, reset_num_timesteps=False); done = target
        yield done, evaluate(model, env, eval_seeds, deterministic=True), time.perf_counter() - t0
