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

import math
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
    ``W LN(x) + c = ((x - mean) (diag(w) W^T)) / sqrt(var + eps) + (W b + c)``: one centring,
    one matmul and the scale applied to the (usually narrower or equal) output. ``norm=None``
    is a plain ``Linear``. ``input_scale`` multiplies the input (folded into the weights: a
    constant of the activation before it). One row (a 1-d ``x``) takes a path of BLAS dot products and Python
    scalars: at one row numpy's per-call cost, not the arithmetic, is what a step pays.
    """

    def __init__(self, linear: nn.Linear, norm: nn.LayerNorm | None = None, input_scale: float = 1.0):
        weight_t, bias = _array(linear.weight).T * np.float32(input_scale), _array(linear.bias)
        self.eps = None
        if norm is not None:
            scale, shift = _array(norm.weight), _array(norm.bias)
            bias = bias + shift @ weight_t
            weight_t = scale[:, None] * weight_t
            self.eps = float(norm.eps)
            self.mean_weights = np.full(weight_t.shape[0], 1.0 / weight_t.shape[0], dtype=np.float32)
        self.weight_t = np.ascontiguousarray(weight_t, dtype=np.float32)
        self.bias = bias.astype(np.float32)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        if self.eps is None:
            y = x @ self.weight_t
        elif x.ndim == 1:
            x = x - np.dot(x, self.mean_weights)
            y = x @ self.weight_t
            y *= 1.0 / math.sqrt(float(np.dot(x, x)) / len(x) + self.eps)
        else:
            x = x - (x @ self.mean_weights)[..., None]
            y = x @ self.weight_t
            y /= np.sqrt((x * x) @ self.mean_weights + np.float32(self.eps))[..., None]
        y += self.bias
        return y


def _twice_gelu(x: np.ndarray) -> np.ndarray:
    """``2 gelu(x) = x (1 + erf(x / sqrt 2))``, the exact (erf) GELU of ``torch.nn.functional.gelu``.

    The factor 1/2 is folded into the next layer's weights (one array operation less per block).
    """
    y = x * _SQRT_HALF
    erf(y, out=y)
    y += 1.0
    y *= x
    return y


class NumpyResidualMLP:
    """:class:`~pfrl_gym.progress.head.ResidualMLP`'s forward on numpy float32 arrays (weights copied once).

    ``x`` is ``(n, F)`` or one row ``(F,)``; a one-row batch ``(1, F)`` runs as one row.
    """

    def __init__(self, mlp: ResidualMLP):
        self.input = _NormalisedLinear(mlp.input)
        # fc2 carries gelu's 1/2 (see _twice_gelu)
        self.blocks = [
            (_NormalisedLinear(b.fc1, b.norm), _NormalisedLinear(b.fc2, input_scale=0.5)) for b in mlp.blocks
        ]
        self.output = _NormalisedLinear(mlp.output, mlp.norm)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        x = np.asarray(x, dtype=np.float32)
        if x.ndim == 2 and len(x) == 1:
            return self(x[0])[None]
        x = self.input(x)
        for fc1, fc2 in self.blocks:
            residual = fc2(_twice_gelu(fc1(x)))
            residual += x
            x = residual
        return self.output(x)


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
    def value(z: np.ndarray, z_goal: np.ndarray) -> np.ndarray | float:
        """``-||z - z_goal||`` over the last axis; a float for one ``(D,)`` embedding."""
        difference = z - z_goal
        if difference.ndim == 1:
            return -math.sqrt(max(float(np.dot(difference, difference)), 1e-12))
        return -np.sqrt(np.maximum(np.sum(difference * difference, axis=-1), 1e-12))
