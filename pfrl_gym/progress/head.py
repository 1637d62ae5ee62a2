"""The Progress Field head ``Phi`` and its metric value (eq. pf_embedding, eq. progress_value)."""

from __future__ import annotations

import torch
from torch import nn

__all__ = ["ResidualMLP", "ValueHead", "ProgressFieldHead", "embedding_distance"]


class ResidualBlock(nn.Module):
    """Pre-LayerNorm residual block: ``x + W2 gelu(W1 LN(x))``."""

    def __init__(self, width: int):
        super().__init__()
        self.norm = nn.LayerNorm(width)
        self.fc1 = nn.Linear(width, width)
        self.fc2 = nn.Linear(width, width)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return x + self.fc2(nn.functional.gelu(self.fc1(self.norm(x))))


class ResidualMLP(nn.Module):
    """``Linear -> n_blocks x ResidualBlock -> LayerNorm -> Linear``: the shared trunk of every value head."""

    def __init__(self, input_dim: int, output_dim: int, hidden_dim: int = 512, n_blocks: int = 2):
        super().__init__()
        self.input = nn.Linear(input_dim, hidden_dim)
        self.blocks = nn.Sequential(*(ResidualBlock(hidden_dim) for _ in range(n_blocks)))
        self.norm = nn.LayerNorm(hidden_dim)
        self.output = nn.Linear(hidden_dim, output_dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return self.output(self.norm(self.blocks(self.input(x))))


def embedding_distance(z_t: torch.Tensor, z_g: torch.Tensor) -> torch.Tensor:
    """``||z_t - z_g||_2`` over the last axis, with a gradient that stays finite at zero distance."""
    squared = (z_t - z_g).pow(2).sum(dim=-1)
    return torch.sqrt(squared.clamp_min(1e-12))


class ValueHead(nn.Module):
    """Interface shared by the Progress Field and its baselines (:mod:`pfrl_gym.progress.baselines`).

    A head maps features to embeddings with :meth:`embed` (applied alike to current,
    next, subgoal and goal features, so one forward serves all of them) and scores a
    pair with :meth:`score`. Prototypes average goal embeddings; the contrastive loss
    compares them where :attr:`supports_contrastive`.
    """

    #: whether embeddings live in a space where goal InfoNCE (eq. pf_contrastive) applies
    supports_contrastive: bool = True

    def embed(self, h: torch.Tensor) -> torch.Tensor:
        raise NotImplementedError

    def score(self, z: torch.Tensor, z_goal: torch.Tensor) -> torch.Tensor:
        """``V`` from an embedding and a goal embedding (broadcast over leading axes)."""
        raise NotImplementedError

    def value(self, h: torch.Tensor, h_goal: torch.Tensor) -> torch.Tensor:
        """``V(o_t, o_g)`` from the features of both."""
        return self.score(self.embed(h), self.embed(h_goal))


class ProgressFieldHead(ValueHead):
    """``z = Phi(h)`` (eq. pf_embedding) and ``V(o_t, o_g) = -||z_t - z_g||`` (eq. progress_value).

    :param feature_dim: size of the features ``h``.
    :param embed_dim: size of the progress space (32 in the paper).
    :param hidden_dim: width of the residual MLP (512 in the paper).
    :param n_blocks: residual blocks.
    """

    def __init__(self, feature_dim: int, embed_dim: int = 32, hidden_dim: int = 512, n_blocks: int = 2):
        super().__init__()
        self.phi = ResidualMLP(feature_dim, embed_dim, hidden_dim, n_blocks)
        self.embed_dim = embed_dim

    def embed(self, h: torch.Tensor) -> torch.Tensor:
        return self.phi(h)

    def score(self, z: torch.Tensor, z_goal: torch.Tensor) -> torch.Tensor:
        return -embedding_distance(z, z_goal)
