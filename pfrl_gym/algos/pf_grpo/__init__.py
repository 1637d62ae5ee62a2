"""PF-GRPO (online PF-RL); ``lambda_prog=0`` is plain GRPO."""

from pfrl_gym.algos.pf_grpo.pf_grpo import (
    FAILURE_GOALS,
    LOSS_AGGREGATIONS,
    PFGRPO,
    PROGRESS_BASELINES,
    PROGRESS_CREDITS,
    PROGRESS_GROUPS,
    PROGRESS_SCALINGS,
    PROGRESS_SOURCES,
    clipped_surrogate,
    dense_levels,
    dense_progress,
    dense_reward_agreement,
    episode_progress,
    graded_rewards,
    grpo_advantages,
    shape_progress_advantages,
)

__all__ = [
    "FAILURE_GOALS",
    "LOSS_AGGREGATIONS",
    "PROGRESS_BASELINES",
    "PROGRESS_CREDITS",
    "PROGRESS_GROUPS",
    "PROGRESS_SCALINGS",
    "PROGRESS_SOURCES",
    "PFGRPO",
    "clipped_surrogate",
    "dense_levels",
    "dense_progress",
    "dense_reward_agreement",
    "episode_progress",
    "graded_rewards",
    "grpo_advantages",
    "shape_progress_advantages",
]
