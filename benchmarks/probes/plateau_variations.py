"""Where a fine-tuned Meta-World policy still fails: the same variations every time, or any of them by chance?

    python benchmarks/probes/plateau_variations.py RUN_DIR [RUN_DIR ...] [--samples 4] [--out FILE]

For each run folder (a pfrl-zoo run: ``.../logs/<algo>/<Env>_1``) this loads the final model and, on each of
the task's 50 variations, runs one deterministic episode (the benchmark's evaluation) and ``--samples``
episodes with sampled actions (the policy's own std, temperature 1, as PF-GRPO and GRPO roll out). It
reports the deterministic success, and the sampled success rate separately on the variations the
deterministic policy solves and on those it fails. If the failed variations' sampled success is near 0,
their GRPO groups carry no signal (all fail) and the plateau is a set of variations the policy cannot reach
by its own exploration; if it is near the solved ones', the failures are chance and more updates should help.
Issue #16 (mw-ft's curves flatten at 0.72-0.86); written up in ``benchmarks/mw-ft-groups/notes.md``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import numpy as np
import torch as th

from pfrl_gym.envs.metaworld import NUM_VARIATIONS
from pfrl_gym.zoo.enjoy import load_run_model
from pfrl_gym.zoo.evaluation import evaluate
from pfrl_gym.zoo.runs import Run


def probe(run_dir: Path, samples: int) -> dict[str, object]:
    """Deterministic and sampled success per variation of ``run_dir``'s final model."""
    run = Run.load(run_dir)
    model, setup = load_run_model(run)
    env = setup.make()
    variations = list(range(NUM_VARIATIONS))
    th.manual_seed(0)
    deterministic = np.asarray(evaluate(model, env, variations, deterministic=True).successes, dtype=bool)
    sampled = np.zeros((NUM_VARIATIONS, samples))
    for k in range(samples):  # seed v + 50 k is variation v again (Meta-World: seed % 50)
        seeds = [v + NUM_VARIATIONS * (k + 1) for v in variations]
        sampled[:, k] = evaluate(model, env, seeds, deterministic=False).successes
    env.close()
    solved, failed = deterministic, ~deterministic
    per_variation = sampled.mean(axis=1)
    return {
        "run": str(run_dir),
        "env": run.options.env_id,
        "algo": run.options.algo,
        "deterministic": float(deterministic.mean()),
        "sampled": float(sampled.mean()),
        "sampled_on_solved": float(per_variation[solved].mean()) if solved.any() else None,
        "sampled_on_failed": float(per_variation[failed].mean()) if failed.any() else None,
        "failed_never_sampled": int((per_variation[failed] == 0).sum()),
        "failed": [int(v) for v in np.flatnonzero(failed)],
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("runs", nargs="+", type=Path)
    parser.add_argument("--samples", type=int, default=4)
    parser.add_argument("--out", type=Path, default=None, help="append one JSON line per run here")
    args = parser.parse_args()
    th.set_num_threads(1)
    for run_dir in args.runs:
        row = probe(run_dir, args.samples)
        print(json.dumps(row), flush=True)
        if args.out is not None:
            with args.out.open("a") as handle:
                handle.write(json.dumps(row) + "\n")


if __name__ == "__main__":
    main()
