"""``pfrl-zoo benchmark``: PF-RL against its baselines, every arm of the protocol on every task and seed.

- :mod:`~pfrl_gym.zoo.benchmark.suite`: suites (``zoo_configs/benchmarks.yml``) and the protocol's arms;
- :mod:`~pfrl_gym.zoo.benchmark.runs`: one (task, arm, seed) run, its folder and record;
- :mod:`~pfrl_gym.zoo.benchmark.progress_quality`: the ``progress_heads`` arm (VOC of the value heads);
- :mod:`~pfrl_gym.zoo.benchmark.runner`: the scheduler (parents first, resumable, local or Ray);
- :mod:`~pfrl_gym.zoo.benchmark.report`: ``results.md``, ``results.csv`` and the PNGs.
"""

from pfrl_gym.zoo.benchmark.runner import SuiteOutcome, run_suite
from pfrl_gym.zoo.benchmark.suite import ARMS, Arm, Suite, list_suites, load_suite

__all__ = ["ARMS", "Arm", "Suite", "SuiteOutcome", "list_suites", "load_suite", "run_suite"]
