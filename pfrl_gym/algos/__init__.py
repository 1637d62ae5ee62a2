"""Policies and algorithms: the chunked policy, group rollouts, PF-AWR and PF-GRPO."""

from pfrl_gym.algos.policies import ChunkedPolicy

__all__ = ["ChunkedPolicy"]
