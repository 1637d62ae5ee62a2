"""Each loss of eq. pf_loss against a hand computation on a tiny batch."""

import math

import pytest
import torch

from pfrl_gym.progress.head import ProgressFieldHead, embedding_distance
from pfrl_gym.progress.losses import (
    expectile_loss,
    expectile_td_loss,
    goal_contrastive_loss,
    step_calibration_loss,
    td_residual,
)


def test_expectile_weights_positive_residuals_by_tau():
    residual = torch.tensor([2.0, -2.0, 0.0])
    assert expectile_loss(residual, 0.7).tolist() == pytest.approx([0.7 * 4, 0.3 * 4, 0.0])


def test_td_loss_by_hand():
    value = torch.tensor([-3.0, -1.0, -2.0])
    target_next = torch.tensor([-1.5, -0.2, -5.0])
    reached = torch.tensor([False, True, False])
    # x = -1 + V_bar(t+) - V(t), with V_bar = 0 where the chunk reaches the goal
    expected_x = [-1 - 1.5 + 3.0, -1 + 0.0 + 1.0, -1 - 5.0 + 2.0]
    assert td_residual(value, target_next, reached).tolist() == pytest.approx(expected_x)
    weights = [0.7, 0.7, 0.3]  # x >= 0 -> tau, x < 0 -> 1 - tau
    expected = sum(w * x * x for w, x in zip(weights, expected_x, strict=True)) / 3
    assert float(expectile_td_loss(value, target_next, reached, 0.7)) == pytest.approx(expected)
    mask = torch.tensor([True, False, True])
    expected_masked = (weights[0] * expected_x[0] ** 2 + weights[2] * expected_x[2] ** 2) / 2
    assert float(expectile_td_loss(value, target_next, reached, 0.7, mask)) == pytest.approx(expected_masked)


def test_td_target_does_not_backpropagate():
    value = torch.tensor([-1.0], requires_grad=True)
    target_next = torch.tensor([-2.0], requires_grad=True)
    expectile_td_loss(value, target_next, torch.tensor([False]), 0.7).backward()
    assert target_next.grad is None and value.grad is not None


def test_step_calibration_by_hand():
    value = torch.tensor([-4.0, -1.0])
    chunks = torch.tensor([3.0, 2.0])
    assert float(step_calibration_loss(value, chunks)) == pytest.approx(((-1.0) ** 2 + 1.0**2) / 2)
    # as an upper bound (a failure's own terminal): only the sample that is too far (4 > 3 chunks) counts
    upper = torch.tensor([True, True])
    assert float(step_calibration_loss(value, chunks, upper_only=upper)) == pytest.approx((1.0**2 + 0.0) / 2)
    mixed = torch.tensor([False, True])
    assert float(step_calibration_loss(value, chunks, upper_only=mixed)) == pytest.approx((1.0 + 0.0) / 2)


def test_goal_infonce_by_hand():
    # three terminals: 0 and 1 successful of task 0, 2 a failure of task 0, 3 a success of task 1
    e = torch.tensor([[1.0, 0.0], [0.0, 1.0], [1.0, 1.0], [-1.0, 0.0]])
    success = torch.tensor([True, True, False, True])
    task = torch.tensor([0, 0, 0, 1])
    alpha = 0.5
    n = torch.nn.functional.normalize(e, dim=-1)
    sim = (n @ n.T / alpha).tolist()
    # anchor 0: P = {1}, N = {2 (same-task failure), 3 (other task)}; same for anchor 1 with P = {0}
    # anchor 3 has no positive (no other success of task 1): skipped; failures are never anchors
    loss_0 = -math.log(math.exp(sim[0][1]) / sum(math.exp(sim[0][j]) for j in (1, 2, 3)))
    loss_1 = -math.log(math.exp(sim[1][0]) / sum(math.exp(sim[1][j]) for j in (0, 2, 3)))
    got = float(goal_contrastive_loss(e, success, task, alpha))
    assert got == pytest.approx((loss_0 + loss_1) / 2, rel=1e-5)


def test_goal_infonce_without_positives_is_zero_and_differentiable():
    e = torch.randn(3, 4, requires_grad=True)
    loss = goal_contrastive_loss(e, torch.tensor([True, False, False]), torch.tensor([0, 0, 1]), 0.05)
    assert float(loss) == 0.0
    loss.backward()
    assert e.grad is not None


def test_progress_value_is_minus_embedding_distance():
    head = ProgressFieldHead(feature_dim=5, embed_dim=3, hidden_dim=16)
    h, h_goal = torch.randn(4, 5), torch.randn(4, 5)
    expected = -torch.linalg.norm(head.embed(h) - head.embed(h_goal), dim=-1)
    torch.testing.assert_close(head.value(h, h_goal), expected)
    assert float(embedding_distance(torch.ones(3), torch.ones(3))) == pytest.approx(0.0, abs=1e-5)
