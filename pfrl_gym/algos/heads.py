"""Action-chunk heads: feature ``h`` -> a distribution over a whole action chunk.

Both heads treat the chunk as ``D = H * A`` independent dimensions; the log-prob
of a chunk is the sum over its dimensions (the ratio in eq. grpo is on whole
chunks). ``temperature`` scales the Gaussian's std, or divides the token logits.
"""

from __future__ import annotations

from abc import ABC, abstractmethod

import numpy as np
import torch as th
from torch import nn
from torch.distributions import Categorical, Distribution, Normal

__all__ = ["ChunkHead", "GaussianChunkHead", "TokenChunkHead", "LOG_STD_MIN", "LOG_STD_MAX"]

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


class ChunkHead(nn.Module, ABC):
    """Interface shared by the action heads; ``actions`` are ``(N, D)`` float tensors."""

    @abstractmethod
    def distribution(self, h: th.Tensor, temperature: float = 1.0) -> Distribution:
        """Per-dimension distribution with batch shape ``(N, D)``."""

    @abstractmethod
    def log_prob(self, distribution: Distribution, actions: th.Tensor) -> th.Tensor:
        """Log-probability of whole chunks, ``(N,)``."""

    @abstractmethod
    def sample(self, distribution: Distribution) -> th.Tensor:
        """Sampled chunks; ``log_prob`` of them is the log-prob of what was sampled."""

    @abstractmethod
    def mode(self, distribution: Distribution) -> th.Tensor:
        """Deterministic chunks."""

    @abstractmethod
    def imitation_loss(self, h: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """The head's native per-sample imitation loss ``l_policy`` of eq. offline_awbc, ``(N,)``."""

    def entropy(self, distribution: Distribution) -> th.Tensor:
        """Entropy of whole chunks (sum over dimensions), ``(N,)``."""
        return distribution.entropy().sum(dim=-1)


def _check_temperature(temperature: float) -> None:
    if not temperature > 0:
        raise ValueError(f"sampling temperature must be > 0, got {temperature}")


class GaussianChunkHead(ChunkHead):
    """Diagonal Gaussian: state-dependent mean, state-independent learned log-std (SB3-style).

    The head works in normalised action units: ``mean = loc + scale * W h`` and
    ``std = scale * exp(log_std)``, with ``loc`` / ``scale`` the demonstrations' per-dimension
    action mean and std (:meth:`set_action_statistics`; 0 and 1 until set). The distribution
    itself is over env actions, so log-probs and ratios need no correction. The log-std is
    clamped to ``[LOG_STD_MIN, LOG_STD_MAX]``; samples are not squashed (``predict`` clips
    them to the action space, as SB3 does).
    """

    def __init__(self, features_dim: int, action_dim: int, log_std_init: float = 0.0):
        super().__init__()
        self.mean = nn.Linear(features_dim, action_dim)
        nn.init.orthogonal_(self.mean.weight, gain=0.01)
        nn.init.zeros_(self.mean.bias)
        self.log_std = nn.Parameter(th.full((action_dim,), float(log_std_init)))
        self.register_buffer("action_loc", th.zeros(action_dim))
        self.register_buffer("action_scale", th.ones(action_dim))

    def set_action_statistics(self, loc: th.Tensor, scale: th.Tensor) -> None:
        """Express the head in units of the data: ``loc`` / ``scale`` per chunk dimension, ``(D,)``."""
        if loc.shape != self.action_loc.shape or scale.shape != self.action_scale.shape:
            raise ValueError(f"action statistics must have shape {tuple(self.action_loc.shape)}")
        if not (th.isfinite(loc).all() and th.isfinite(scale).all() and (scale > 0).all()):
            raise ValueError("action statistics must be finite with a positive scale")
        self.action_loc.copy_(loc)
        self.action_scale.copy_(scale)

    def distribution(self, h: th.Tensor, temperature: float = 1.0) -> Normal:
        _check_temperature(temperature)
        mean = self.action_loc + self.action_scale * self.mean(h)
        std = self.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).exp() * self.action_scale * temperature
        return Normal(mean, std.expand_as(mean), validate_args=False)

    def residual_log_std(self, h: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """``log(rms(a - mean) / scale)`` per dimension: the log-std that maximises the likelihood
        of ``actions`` under the current mean (what :meth:`calibrate_std` sets)."""
        with th.no_grad():
            residual = (actions - self.distribution(h).mean) / self.action_scale
            return residual.pow(2).mean(dim=0).sqrt().clamp(min=1e-6).log()

    def log_prob(self, distribution: Distribution, actions: th.Tensor) -> th.Tensor:
        return distribution.log_prob(actions).sum(dim=-1)

    def sample(self, distribution: Distribution) -> th.Tensor:
        return distribution.sample()

    def mode(self, distribution: Distribution) -> th.Tensor:
        return distribution.mean

    def imitation_loss(self, h: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Negative log-likelihood of the chunk."""
        return -self.log_prob(self.distribution(h), actions)


class TokenChunkHead(ChunkHead):
    """OpenVLA-style action tokens: each dimension is a categorical over ``n_bins`` uniform bins.

    Bin ``i`` of dimension ``d`` covers ``[low_d + i w_d, low_d + (i + 1) w_d)`` with
    ``w_d = (high_d - low_d) / n_bins``; its action value is the bin centre. A
    continuous action maps to the bin that contains it (= the nearest centre;
    values outside ``[low, high]`` go to the end bins).
    """

    def __init__(self, features_dim: int, low: np.ndarray, high: np.ndarray, n_bins: int = 256):
        super().__init__()
        low, high = np.asarray(low, dtype=np.float32).ravel(), np.asarray(high, dtype=np.float32).ravel()
        if not (np.all(np.isfinite(low)) and np.all(np.isfinite(high))):
            raise ValueError("the token head needs a bounded action space (finite low and high)")
        if np.any(high <= low):
            raise ValueError("the token head needs high > low in every action dimension")
        if n_bins < 2:
            raise ValueError(f"n_bins must be >= 2, got {n_bins}")
        self.n_bins = int(n_bins)
        self.action_dim = len(low)
        self.register_buffer("low", th.as_tensor(low))
        self.register_buffer("bin_width", th.as_tensor((high - low) / n_bins))
        self.logits = nn.Linear(features_dim, self.action_dim * self.n_bins)
        nn.init.orthogonal_(self.logits.weight, gain=0.01)
        nn.init.zeros_(self.logits.bias)

    def to_bins(self, actions: th.Tensor) -> th.Tensor:
        """Index of the bin holding each action value, ``(N, D)`` int64."""
        index = th.floor((actions - self.low) / self.bin_width)
        return index.clamp(0, self.n_bins - 1).long()

    def bin_centres(self, bins: th.Tensor) -> th.Tensor:
        """Action value of each bin index."""
        return self.low + (bins.to(self.low.dtype) + 0.5) * self.bin_width

    def _logits(self, h: th.Tensor) -> th.Tensor:
        return self.logits(h).view(len(h), self.action_dim, self.n_bins)

    def distribution(self, h: th.Tensor, temperature: float = 1.0) -> Categorical:
        _check_temperature(temperature)
        return Categorical(logits=self._logits(h) / temperature, validate_args=False)

    def log_prob(self, distribution: Distribution, actions: th.Tensor) -> th.Tensor:
        return distribution.log_prob(self.to_bins(actions)).sum(dim=-1)

    def sample(self, distribution: Distribution) -> th.Tensor:
        return self.bin_centres(distribution.sample())

    def mode(self, distribution: Distribution) -> th.Tensor:
        return self.bin_centres(distribution.logits.argmax(dim=-1))

    def imitation_loss(self, h: th.Tensor, actions: th.Tensor) -> th.Tensor:
        """Cross-entropy of the nearest bins, summed over the chunk's dimensions."""
        logits = self._logits(h).transpose(1, 2)  # (N, n_bins, D) as cross_entropy expects
        return nn.functional.cross_entropy(logits, self.to_bins(actions), reduction="none").sum(dim=-1)
