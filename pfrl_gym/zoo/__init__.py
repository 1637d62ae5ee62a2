"""``pfrl-zoo``, the command line of pfrl-gym, in the style of rl-baselines3-zoo.

Subcommands (:mod:`pfrl_gym.zoo.cli`): ``train`` (:mod:`~pfrl_gym.zoo.train`), ``collect``,
``enjoy``, ``plot`` and ``pipeline``. The algorithm table is :data:`pfrl_gym.zoo.algos.ALGORITHMS`;
hyperparameters come from ``zoo_configs/<algo>.yml`` (:mod:`~pfrl_gym.zoo.config`).
"""

from pfrl_gym.zoo.algos import ALGORITHMS, AlgoSpec, get_algo, register_with_rl_zoo
from pfrl_gym.zoo.errors import ZooError

__all__ = ["ALGORITHMS", "AlgoSpec", "ZooError", "get_algo", "register_with_rl_zoo"]
