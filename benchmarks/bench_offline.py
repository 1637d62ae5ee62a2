"""Offline PF-RL on Meta-World (issue #4): BC vs PF-AWR from the same noisy demonstrations, equal gradient steps.

    python benchmarks/bench_offline.py [--jobs 2] [extra pfrl-zoo benchmark flags]

A view of the ``mw-dev`` suite (zoo_configs/benchmarks.yml: 10 demonstrations per task at action
noise 0.3, 3 seeds, each of Meta-World's 50 task variations once, deterministic actions) on
``assembly-v3``, ``shelf-place-v3`` and ``pick-place-wall-v3``, arms ``bc`` and ``pf_awr``.
Runs already finished in ``benchmarks/mw-dev/runs`` are reused, missing ones are trained.
Writes benchmarks/offline.md (and offline.csv, offline_*.png).
"""

from __future__ import annotations

import sys

from pfrl_gym.zoo.cli import main

TASKS = ["pfrl_gym/MetaWorld-assembly-v3", "pfrl_gym/MetaWorld-shelf-place-v3", "pfrl_gym/MetaWorld-pick-place-wall-v3"]

if __name__ == "__main__":
    argv = ["benchmark", "--suite", "mw-dev", "--tasks", *TASKS, "--arms", "bc", "pf_awr"]
    argv += ["--out", "benchmarks/mw-dev", "--report", "benchmarks/offline.md", *sys.argv[1:]]
    sys.argv = ["pfrl-zoo", *argv]
    sys.exit(main(argv))
