"""PF-GRPO (online PF-RL); ``lambda_prog=0`` is plain GRPO."""

from pfrl_gym.algos.pf_grpo.pf_grpo import (
    LOSS_AGGREGATIONS,
    PFGRPO,
    PROGRESS_BASELINES,
    PROGRESS_SCALINGS,
    clipped_surrogate,
    grpo_advantages,
    shape_progress_advantages,
)

__all__ = [
    "LOSS_AGGREGATIONS",
    "PROGRESS_BASELINES",
    "PROGRESS_SCALINGS",
    "PFGRPO",
    "clipped_surrogate",
    "grpo_advantages",
    "shape_progress_advantages",
]
