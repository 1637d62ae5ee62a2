"""PF-GRPO (online PF-RL); ``lambda_prog=0`` is plain GRPO."""

from pfrl_gym.algos.pf_grpo.pf_grpo import PFGRPO, grpo_advantages

__all__ = ["PFGRPO", "grpo_advantages"]
