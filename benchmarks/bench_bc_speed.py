"""How long a BC run trains (issue #15 goal: 3000 steps on Meta-World in under 30 s on one core).

    python benchmarks/bench_bc_speed.py [--task assembly] [--steps 3000] [--repeats 2]

Trains ``pfrl-zoo train --algo bc``'s model (zoo_configs/bc.yml defaults: 512-wide MLP trunk,
batch 256, normalised inputs, no field training) on 10 noisy demonstrations of a Meta-World task
with one torch thread, and times ``learn`` alone (the gradient steps and the std calibration):
wall seconds and the process's CPU seconds (the CPU time is what a step costs whatever else runs
on the machine). The transformer trunk (``policy_kwargs: {trunk: transformer}``) is timed on
``--transformer-steps`` steps. Writes benchmarks/bc_speed.md.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import torch as th

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402
from bench_imitation import Dataset, collect  # noqa: E402


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="assembly")
    parser.add_argument("--steps", type=int, default=3000)
    parser.add_argument("--repeats", type=int, default=2)
    parser.add_argument("--transformer-steps", type=int, default=100)
    args = parser.parse_args()
    th.set_num_threads(1)
    from pfrl_gym.algos.pf_awr import PFAWR
    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.config import model_kwargs, resolve_config
    from pfrl_gym.zoo.train import env_setup

    env_id = f"pfrl_gym/MetaWorld-{args.task}-v3"
    dataset = collect(Dataset("mw10", env_id, 10, 0.3, None))
    spec = get_algo("bc")
    config = resolve_config(spec, env_id)
    rows = []
    arms = [("mlp", None, args.steps)] * args.repeats + [
        ("transformer", {"trunk": "transformer"}, args.transformer_steps)
    ]
    for repeat, (trunk, policy_kwargs, steps) in enumerate(arms):
        kwargs = model_kwargs(spec, config)
        if policy_kwargs is not None:
            kwargs["policy_kwargs"] = policy_kwargs
        env = env_setup(spec, env_id, config).make()
        model = PFAWR(env=env, dataset=dataset, seed=repeat, **kwargs)
        wall, cpu = time.perf_counter(), time.process_time()
        model.learn(steps, log_interval=0)
        wall, cpu = time.perf_counter() - wall, time.process_time() - cpu
        rows.append(
            f"| {trunk} | {steps} | {wall:.1f} | {cpu:.1f} | {1000 * wall / steps:.2f} | {1000 * cpu / steps:.2f} |"
        )
        env.close()
    body = __doc__.split("\n\n", 2)[2].strip()
    body += f"\n\nGradient steps on {env_id}:\n\n"
    body += "| trunk | steps | learn wall s | learn CPU s | wall ms per step | CPU ms per step |\n"
    body += "|---|---|---|---|---|---|\n"
    body += "\n".join(rows)
    write_report("bc_speed.md", "BC training speed on one core", body)


if __name__ == "__main__":
    main()
