"""Progress Field losses as pure functions of tensors (METHOD.md "Losses", gamma = 1).

Each takes already-computed values/embeddings, so it can be checked against a
hand computation on a tiny batch, and :class:`ProgressField` composes them
(eq. pf_loss).
"""

from __future__ import annotations

import torch
from torch.nn import functional as F

__all__ = [
    "expectile_loss",
    "td_residual",
    "expectile_td_loss",
    "step_calibration_loss",
    "goal_contrastive_loss",
]


def expectile_loss(residual: torch.Tensor, expectile: float) -> torch.Tensor:
    """``l2^tau(x) = |tau - 1(x < 0)| x^2``, elementwise."""
    weight = torch.where(residual < 0, 1.0 - expectile, expectile)
    return weight * residual.pow(2)


def td_residual(
    value: torch.Tensor, target_next_value: torch.Tensor, reached: torch.Tensor, gamma: float = 1.0
) -> torch.Tensor:
    """``x = -1[o_t != o_g] + gamma * V_bar(o_{t+}, o_g) - V(o_t, o_g)`` (eq. pf_td, eq. progress_advantage).

    :param value: ``V(o_t, o_g)``.
    :param target_next_value: ``V_bar(o_{t+}, o_g)``; ignored where the chunk reaches the goal.
    :param reached: bool, ``o_{t+}`` is the goal itself, so ``V_bar(o_g, o_g) = 0`` exactly.
        (``o_t`` is never the goal: sampled ``t`` is always before ``g``, so the reward is -1.)
    """
    bootstrap = torch.where(reached, torch.zeros_like(target_next_value), target_next_value)
    return -1.0 + gamma * bootstrap - value


def expectile_td_loss(
    value: torch.Tensor,
    target_next_value: torch.Tensor,
    reached: torch.Tensor,
    expectile: float,
    mask: torch.Tensor | None = None,
) -> torch.Tensor:
    """``L_td = E[l2^tau(x)]`` (eq. pf_td), averaged over ``mask`` when given."""
    losses = expectile_loss(td_residual(value, target_next_value.detach(), reached), expectile)
    return _masked_mean(losses, mask)


def step_calibration_loss(
    value: torch.Tensor,
    chunks_to_goal: torch.Tensor,
    mask: torch.Tensor | None = None,
    upper_only: torch.Tensor | None = None,
) -> torch.Tensor:
    """``L_step = E[(V(o_t, o_g) + d(t, g))^2]`` with ``d = (g - t) / H`` (eq. pf_step).

    :param upper_only: bool per sample: there ``d`` is only an upper bound on the distance (the
        trajectory took ``d`` chunks, a shorter way may exist), so only ``-V > d`` is penalised:
        ``relu(-V - d)^2``.
    """
    error = value + chunks_to_goal
    if upper_only is not None:
        error = torch.where(upper_only, error.clamp(max=0.0), error)
    return _masked_mean(error.pow(2), mask)


def goal_contrastive_loss(
    goal_embeddings: torch.Tensor, success: torch.Tensor, task: torch.Tensor, temperature: float
) -> torch.Tensor:
    """Goal InfoNCE over terminal embeddings (eq. pf_contrastive).

    With ``e = normalize(z_g)`` and ``s_ij = cos(e_i, e_j) / alpha``, for every anchor
    ``i`` that is a successful terminal: positives ``P(i)`` are the other successful
    terminals of the same task; negatives ``N(i)`` the failed terminals of the same task
    and all terminals of other tasks. The loss is
    ``-mean_i log(sum_P exp s_ij / sum_{P u N} exp s_ij)`` over anchors with a
    non-empty ``P(i)``; 0 when no anchor has one.
    """
    e = F.normalize(goal_embeddings, dim=-1)
    logits = e @ e.T / temperature
    same_task = task[:, None] == task[None, :]
    not_self = ~torch.eye(len(task), dtype=torch.bool, device=task.device)
    positive = same_task & success[None, :] & success[:, None] & not_self
    negative = (same_task & ~success[None, :]) | ~same_task
    anchors = success & positive.any(dim=1)
    if not anchors.any():
        return goal_embeddings.sum() * 0.0
    neg_inf = torch.finfo(logits.dtype).min
    log_positive = torch.logsumexp(logits.masked_fill(~positive, neg_inf), dim=1)
    log_all = torch.logsumexp(logits.masked_fill(~(positive | negative), neg_inf), dim=1)
    return -(log_positive - log_all)[anchors].mean()


def _masked_mean(values: torch.Tensor, mask: torch.Tensor | None) -> torch.Tensor:
    if mask is None:
        return values.mean()
    weight = mask.to(values.dtype)
    return (values * weight).sum() / weight.sum().clamp_min(1.0)
