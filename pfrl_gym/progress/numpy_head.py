"""A numpy copy of the Progress Field head for evaluating one observation at a time.

At one row per call, a torch forward of the head is dominated by per-operator dispatch
(each ``Linear``, ``LayerNorm`` and ``gelu`` costs tens of microseconds on CPU however
small its input), which made the single-env :class:`~pfrl_gym.wrappers.ProgressRewardWrapper`
cost more than a Meta-World physics step (``benchmarks/wrapper_overhead.md``). The same
arithmetic in numpy on float32 arrays is a few microseconds per operator. The copy is a
snapshot: it does not follow later optimiser steps, so its owner rebuilds it when the
field's ``num_updates`` changes (:class:`FieldSnapshot`).

Only the metric head (:class:`~pfrl_gym.progress.head.ProgressFieldHead`, eq. pf_embedding
and eq. progress_value) has a numpy form; :func:`supports_numpy` says whether a head does.
"""

from __future__ import annotations

from typing import TYPE_CHECKING

import numpy as np
import torch
from scipy.special import erf
from torch import nn

from pfrl_gym.progress.head import ProgressFieldHead, ResidualMLP, ValueHead

if TYPE_CHECKING:
    from pfrl_gym.progress.field import ProgressField

__all__ = ["NumpyResidualMLP", "FieldSnapshot", "supports_numpy"]

_SQRT_HALF = np.float32(np.sqrt(0.5))


def _array(tensor: torch.Tensor) -> np.ndarray:
    return tensor.detach().cpu().numpy().astype(np.float32, copy=True)


class _NormalisedLinear:
    """``Linear(LayerNorm(x))`` with the norm's affine folded into the linear map.

    ``LN(x) = x_hat * w + b`` with ``x_hat = (x - mean) / sqrt(var + eps)``, so
    ``W LN(x) + c = x_hat (diag(w) W^T) + (W b + c)``: one normalisation and one matmul.
    ``norm=None`` is a plain ``Linear``.
    """

    def __init__(self, linear: nn.Linear, norm: nn.LayerNorm | None = None):
        weight_t, bias = _array(linear.weight).T, _array(linear.bias)
        self.eps = None
        if norm is not None:
            scale, shift = _array(norm.weight), _array(norm.bias)
            bias = bias + shift @ weight_t
            weight_t = scale[:, None] * weight_t
            self.eps = np.float32(norm.eps)
        self.weight_t = np.ascontiguousarray(weight_t, dtype=np.float32)
        self.bias = bias.astype(np.float32)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.eps is not None:
            inverse_width = np.float32(1.0 / x.shape[-1])
            x = x - np.add.reduce(x, axis=-1, keepdims=True) * inverse_width
            variance = np.add.reduce(x * x, axis=-1, keepdims=True) * inverse_width
            x = x / np.sqrt(variance + self.eps)
        return x @ self.weight_t + self.bias


def _gelu(x: np.ndarray) -> np.ndarray:
    """The exact (erf) GELU, as ``torch.nn.functional.gelu``'s default."""
    return 0.5 * x * (1.0 + erf(x * _SQRT_HALF))


class NumpyResidualMLP:
    """:class:`~pfrl_gym.progress.head.ResidualMLP`'s forward on numpy float32 arrays (weights copied once)."""

    def __init__(self, mlp: ResidualMLP):
        self.input = _NormalisedLinear(mlp.input)
        self.blocks = [(_NormalisedLinear(b.fc1, b.norm), _NormalisedLinear(b.fc2)) for b in mlp.blocks]
        self.output = _NormalisedLinear(mlp.output, mlp.norm)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = self.input(np.asarray(x, dtype=np.float32))
        for fc1, fc2 in self.blocks:
            x = x + fc2(_gelu(fc1(x)))
        return self.output(x).astype(np.float32, copy=False)


def supports_numpy(head: ValueHead) -> bool:
    """Whether ``head`` has a numpy form (the metric head of eq. progress_value)."""
    return type(head) is ProgressFieldHead


class FieldSnapshot:
    """The field's target head and goal prototypes as numpy, valid for one ``num_updates``.

    ``embed(h)`` is ``Phi_target(h)`` (eq. pf_embedding) and ``value(z, z_goal)`` is
    ``-||z - z_goal||`` (eq. progress_value), numpy in and out; ``prototype(task)`` is the
    task's goal prototype or ``None``. :meth:`current` says whether the field has been
    updated since the snapshot was taken.
    """

    def __init__(self, field: ProgressField):
        if not supports_numpy(field.target_head):
            raise TypeError(f"{type(field.target_head).__name__} has no numpy form; only ProgressFieldHead does")
        self.field = field
        self.num_updates = field.num_updates
        self.embed = NumpyResidualMLP(field.target_head.phi)
        self.prototypes = {k: _array(v) for k, v in field.prototypes.vectors.items() if field.prototypes.ready(k)}

    def current(self) -> bool:
        return self.field.num_updates == self.num_updates

    def prototype(self, task_index: int) -> np.ndarray | None:
        return self.prototypes.get(task_index)

    @staticmethod
    def value(z: np.ndarray, z_goal: np.ndarray) -> np.ndarray:
        difference = z - z_goal
        return -np.sqrt(np.maximum(np.sum(difference * difference, axis=-1), 1e-12))
