"""Per-task goal prototypes: EMA of successful terminal embeddings (METHOD.md "Objects")."""

from __future__ import annotations

import torch

__all__ = ["GoalPrototypes"]


class GoalPrototypes:
    """One embedding per task index, started at its first successful terminals, then their EMA.

    ``p_k <- m * p_k + (1 - m) * mean(z_g of successful terminals of task k in the batch)``,
    applied only when the batch holds such terminals. The first such batch sets ``p_k`` to its
    mean: the paper's rule for a task first met online (its held-out experiment initialises the
    prototype from the first successful rollouts). The paper's random initialisation would only
    differ in keeping ``m^n`` of a random vector in ``p_k`` after ``n`` updates (36% after the 20
    updates of one PF-GRPO iteration); before its first update a prototype is not *ready* and
    :meth:`get` returns ``None``, so it is never read.

    :param embed_dim: embedding size.
    :param momentum: EMA momentum ``m``.
    """

    def __init__(self, embed_dim: int, momentum: float = 0.95, device: torch.device | str = "cpu"):
        if not 0.0 <= momentum < 1.0:
            raise ValueError(f"prototype momentum must be in [0, 1), got {momentum}")
        self.embed_dim = int(embed_dim)
        self.momentum = float(momentum)
        self.device = torch.device(device)
        self.vectors: dict[int, torch.Tensor] = {}
        self.updates: dict[int, int] = {}

    @torch.no_grad()
    def update(self, embeddings: torch.Tensor, task: torch.Tensor, success: torch.Tensor) -> int:
        """EMA step from a batch of terminal embeddings; returns how many prototypes moved."""
        moved = 0
        for k in torch.unique(task[success]).tolist():
            batch_mean = embeddings[success & (task == k)].mean(dim=0)
            if self.ready(int(k)):
                batch_mean = self.momentum * self.vectors[int(k)] + (1.0 - self.momentum) * batch_mean
            self.vectors[int(k)] = batch_mean
            self.updates[int(k)] = self.updates.get(int(k), 0) + 1
            moved += 1
        return moved

    def ready(self, task: int) -> bool:
        return self.updates.get(task, 0) > 0

    def get(self, task: int) -> torch.Tensor | None:
        """The prototype of ``task``, or ``None`` while it has never been updated."""
        return self.vectors[task] if self.ready(task) else None

    def to(self, device: torch.device | str) -> GoalPrototypes:
        self.device = torch.device(device)
        self.vectors = {k: v.to(self.device) for k, v in self.vectors.items()}
        return self

    def state_dict(self) -> dict:
        tasks = sorted(self.vectors)
        return {
            "embed_dim": self.embed_dim,
            "momentum": self.momentum,
            "tasks": tasks,
            "vectors": torch.stack([self.vectors[k].cpu() for k in tasks]) if tasks else torch.zeros(0),
            "updates": [self.updates[k] for k in tasks],
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore :meth:`state_dict`'s output (the random generator older checkpoints hold is not needed)."""
        self.embed_dim, self.momentum = int(state["embed_dim"]), float(state["momentum"])
        self.vectors = {int(k): v.to(self.device) for k, v in zip(state["tasks"], state["vectors"], strict=True)}
        self.updates = {int(k): int(n) for k, n in zip(state["tasks"], state["updates"], strict=True)}
