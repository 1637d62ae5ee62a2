"""PF-AWR (offline PF-RL); ``beta=None`` is plain behaviour cloning."""

from pfrl_gym.algos.pf_awr.pf_awr import PFAWR

__all__ = ["PFAWR"]
