"""Online PF-RL on Meta-World (issues #5 and #10): GRPO, PF-GRPO and online PF-AWR at equal env-step budgets.

    python benchmarks/bench_online.py [--jobs 2] [extra pfrl-zoo benchmark flags]

A view of the ``mw-dev`` suite (zoo_configs/benchmarks.yml) on ``assembly-v3``, ``shelf-place-v3``
and ``pick-place-wall-v3``: the controlled comparison (``bc_grpo`` vs ``bc_pf_grpo``, both from the
same BC checkpoint), the paper's protocol (``bc_grpo`` vs ``pf_awr_pf_grpo``: BC -> GRPO against
PF-AWR -> PF-GRPO) and the conservative online PF-AWR (``pf_awr_online``), 3 seeds, success vs env
steps, and the training-time ratio PF-GRPO / GRPO at equal steps. Runs already finished in
``benchmarks/mw-dev/runs`` are reused. Writes benchmarks/online.md (and online.csv, online_*.png).
"""

from __future__ import annotations

import sys

from pfrl_gym.zoo.cli import main

TASKS = ["pfrl_gym/MetaWorld-assembly-v3", "pfrl_gym/MetaWorld-shelf-place-v3", "pfrl_gym/MetaWorld-pick-place-wall-v3"]
ARMS = ["bc_grpo", "bc_pf_grpo", "pf_awr_pf_grpo", "pf_awr_online"]

if __name__ == "__main__":
    argv = ["benchmark", "--suite", "mw-dev", "--tasks", *TASKS, "--arms", *ARMS]
    argv += ["--out", "benchmarks/mw-dev", "--report", "benchmarks/online.md", *sys.argv[1:]]
    sys.argv = ["pfrl-zoo", *argv]
    sys.exit(main(argv))
