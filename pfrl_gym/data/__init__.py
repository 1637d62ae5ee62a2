"""Trajectories, the Progress-Field buffer, and demonstration datasets (Minari)."""

from pfrl_gym.data.buffer import TrajectoryBuffer, TupleBatch
from pfrl_gym.data.demos import collect_demos, dataset_summary, default_dataset_id, load_demos
from pfrl_gym.data.trajectory import Trajectory, check_finite

__all__ = [
    "Trajectory",
    "TrajectoryBuffer",
    "TupleBatch",
    "check_finite",
    "collect_demos",
    "dataset_summary",
    "default_dataset_id",
    "load_demos",
]
