"""pfrl-gym: Progress Field Reinforcement Learning for Gymnasium and Stable-Baselines3.

Importing the package registers its environments (``gym.make("pfrl_gym/PointReach-v0")``).
The method's core, :mod:`pfrl_gym.progress`, is plain torch and can be used alone.
"""

from pfrl_gym import envs as _envs  # noqa: F401  (registers env ids)
from pfrl_gym.data import Trajectory, TrajectoryBuffer
from pfrl_gym.progress import ProgressField

__version__ = "0.1.0"
__all__ = ["ProgressField", "Trajectory", "TrajectoryBuffer", "__version__"]
