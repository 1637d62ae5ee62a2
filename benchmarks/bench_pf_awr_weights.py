"""Why PF-AWR trails BC on mw-dev: the A_prog weights its finished runs give their successful demonstrations.

    python benchmarks/bench_pf_awr_weights.py [--suite-dir benchmarks/mw-dev]

For every ``pf_awr`` run of the suite folder, the final field scores each successful
demonstration's chunks (``A_prog`` with the run's own policy features, eq. progress_advantage)
and the weights ``min(exp(A_prog / beta), weight_max)`` of eq. offline_awbc are tallied: how
far ``A_prog`` strays from the calibrated ``-1 + 1 = 0`` of an on-pace chunk, and how many chunks
the weighting all but drops (< 0.1) or clips. Writes benchmarks/offline-why/weights.md.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch
from _report import write_report

from pfrl_gym.algos.common import as_policy_trajectory
from pfrl_gym.algos.pf_awr import PFAWR
from pfrl_gym.data import load_demos
from pfrl_gym.zoo.runs import Run


def main() -> None:
    parser = argparse.ArgumentParser()
    parser.add_argument("--suite-dir", default="benchmarks/mw-dev")
    args = parser.parse_args()
    torch.set_num_threads(1)
    rows = []
    for task_dir in sorted(Path(args.suite_dir, "runs").iterdir()):
        demos = [d for d in load_demos(task_dir / "demos") if d.success]
        for record_path in sorted(task_dir.glob("pf_awr/seed*/result.json")):
            record = json.loads(record_path.read_text())
            run = Run.load(record["run_path"])
            model = PFAWR.load(run.model_file("final"), device="cpu")
            trajectories = [as_policy_trajectory(d, model.observation_space) for d in demos]
            advantage = np.concatenate(model.progress_field.advantages(trajectories, model.policy.flat_encoder))
            weights = np.minimum(np.exp(advantage / model.beta), model.weight_max)
            rows.append(
                f"| {task_dir.name.replace('pfrl_gym-', '')} | {record['seed']} | {record['success']:.2f} | "
                f"{advantage.mean():+.2f} | {advantage.std():.2f} | {advantage.min():.1f} | "
                f"{np.mean(weights < 0.1):.3f} | "
                f"{np.mean(weights >= model.weight_max):.3f} | {weights.mean():.2f} |"
            )
    body = f"""
Runs: the `pf_awr` arm of `{args.suite_dir}` (beta and weight_max of each run's config: 1.5 and 5).
Chunks: every env step of every successful demonstration of the task as a chunk start (the
imitation samples of PF-AWR). A calibrated field gives an on-pace chunk `A_prog = 0`.

| task | seed | PF-AWR success | A_prog mean | A_prog std | A_prog min | weight < 0.1 | weight at clip | weight mean |
|---|---:|---:|---:|---:|---:|---:|---:|---:|
{chr(10).join(rows)}
"""
    write_report("offline-why/weights.md", "PF-AWR imitation weights on the mw-dev demonstrations", body)


if __name__ == "__main__":
    main()
