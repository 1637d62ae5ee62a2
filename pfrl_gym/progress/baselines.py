"""The paper's comparison heads (Appendix "Additional comparison with scalar prediction variants").

Both plug into :class:`~pfrl_gym.progress.field.ProgressField` through ``head=``
(``"scalar"`` / ``"readout"``) and train with the same update loop, so only the value
parameterisation differs:

- :class:`DirectScalarHead`: ``V = MLP([h_t, h_g])``, trained with TD + step
  calibration and no contrastive term. Its embedding is the raw feature, so a
  prototype is the mean terminal feature, as the paper does for this baseline.
- :class:`MLPReadoutHead`: ``V = MLP([Phi(h_t), Phi(h_g)])``, keeping the projection
  ``Phi`` and the goal contrastive loss on ``Phi(h_g)``.
"""

from __future__ import annotations

import torch

from pfrl_gym.progress.head import ResidualMLP, ValueHead

__all__ = ["DirectScalarHead", "MLPReadoutHead"]


def _pair(z: torch.Tensor, z_goal: torch.Tensor) -> torch.Tensor:
    z, z_goal = torch.broadcast_tensors(z, z_goal)
    return torch.cat([z, z_goal], dim=-1)


class DirectScalarHead(ValueHead):
    """``V(o_t, o_g) = MLP([h_t, h_g])``: progress predicted as a standalone scalar."""

    supports_contrastive = False

    def __init__(self, feature_dim: int, hidden_dim: int = 512, n_blocks: int = 2):
        super().__init__()
        self.mlp = ResidualMLP(2 * feature_dim, 1, hidden_dim, n_blocks)

    def embed(self, h: torch.Tensor) -> torch.Tensor:
        return h

    def score(self, z: torch.Tensor, z_goal: torch.Tensor) -> torch.Tensor:
        return self.mlp(_pair(z, z_goal)).squeeze(-1)


class MLPReadoutHead(ValueHead):
    """``V(o_t, o_g) = MLP([z_t, z_g])`` with ``z = Phi(h)``: the projection kept, the metric replaced."""

    def __init__(self, feature_dim: int, embed_dim: int = 32, hidden_dim: int = 512, n_blocks: int = 2):
        super().__init__()
        self.phi = ResidualMLP(feature_dim, embed_dim, hidden_dim, n_blocks)
        self.readout = ResidualMLP(2 * embed_dim, 1, hidden_dim, 1)
        self.embed_dim = embed_dim

    def embed(self, h: torch.Tensor) -> torch.Tensor:
        return self.phi(h)

    def score(self, z: torch.Tensor, z_goal: torch.Tensor) -> torch.Tensor:
        return self.readout(_pair(z, z_goal)).squeeze(-1)
