"""ChunkedPolicy: a small VLA-style policy, (instruction, state) -> action chunk.

The paper's policies are VLAs: a backbone reads the instruction and observation,
its last hidden state ``h`` is decoded into a chunk of ``H`` actions. This is the
same shape at CPU scale: a trunk (transformer or MLP, :mod:`pfrl_gym.algos.trunks`)
gives ``h``; an action head (:mod:`pfrl_gym.algos.heads`) gives a distribution
over the whole chunk. The Progress Field reads ``h`` with the gradient stopped
(METHOD.md: "Progress-Field gradients never flow into ``h``").

There is no value head: PFAWR weights imitation (eq. offline_awbc) and PFGRPO uses
group-relative plus progress advantages (eq. grpo), neither needs a critic.
"""

from __future__ import annotations

from collections.abc import Sequence
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces
from stable_baselines3.common.policies import BasePolicy
from stable_baselines3.common.type_aliases import PyTorchObs, Schedule

from pfrl_gym.algos.heads import ChunkHead, GaussianChunkHead, TokenChunkHead
from pfrl_gym.algos.trunks import MlpTrunk, Observation, ObservationLayout, TransformerTrunk

__all__ = ["ChunkedPolicy", "DEFAULT_ACTION_HEAD", "DEFAULT_LEARNING_RATE"]

# Chosen by measurement (benchmarks/bench_policy_heads.py -> benchmarks/policy_heads.md): on BC from
# 100 noisy PointReach demos the Gaussian head succeeded 1.00 (both trunks, deterministic and sampled) vs
# 0.72-0.82 deterministic for 256-bin tokens, and was no slower per gradient step.
DEFAULT_ACTION_HEAD = "gaussian"
DEFAULT_LEARNING_RATE = 3e-4
TRUNKS = ("transformer", "mlp")
ACTION_HEADS = ("gaussian", "tokens")


class ChunkedPolicy(BasePolicy):
    """Instruction-conditioned action-chunk policy (an SB3 ``BasePolicy``).

    Observation: a ``Box`` (state only), ``Dict(instruction=word ids, state=Box)``
    (:class:`pfrl_gym.wrappers.InstructionWrapper`) or ``Dict(state=Box, task=Discrete)``.
    Every method also accepts the flat ``gymnasium.spaces.flatten`` vector of the
    observation, shape ``(N, flatdim)``. Action: a ``Box``, typically the
    ``H * A`` chunk of :class:`pfrl_gym.wrappers.ActionChunkWrapper`.

    :param observation_space: observation space.
    :param action_space: ``Box`` action space (the whole chunk).
    :param lr_schedule: SB3 learning-rate schedule; ``None`` means ``DEFAULT_LEARNING_RATE``.
    :param trunk: ``"transformer"`` (pre-LN encoder over readout, word and state tokens)
        or ``"mlp"`` (mean word embedding concatenated with the state).
    :param action_head: ``"gaussian"`` (diagonal Gaussian, NLL imitation loss) or
        ``"tokens"`` (``n_bins`` categorical bins per dimension, cross-entropy loss).
    :param d_model: transformer width; also the word/task embedding size of the MLP trunk.
    :param n_layers: transformer layers.
    :param n_heads: attention heads.
    :param state_token_dim: state values per transformer state token.
    :param mlp_hidden: MLP trunk layer sizes (the last is ``features_dim``).
    :param n_bins: bins per action dimension of the token head.
    :param log_std_init: initial log-std of the Gaussian head.
    :param optimizer_class: optimiser (AdamW, as the paper).
    :param optimizer_kwargs: extra optimiser arguments, learning rate excluded.
    """

    def __init__(
        self,
        observation_space: spaces.Space,
        action_space: spaces.Space,
        lr_schedule: Schedule | None = None,
        trunk: str = "transformer",
        action_head: str = DEFAULT_ACTION_HEAD,
        d_model: int = 128,
        n_layers: int = 2,
        n_heads: int = 4,
        state_token_dim: int = 8,
        mlp_hidden: Sequence[int] = (256, 256),
        n_bins: int = 256,
        log_std_init: float = 0.0,
        optimizer_class: type[th.optim.Optimizer] = th.optim.AdamW,
        optimizer_kwargs: dict[str, Any] | None = None,
        normalize_images: bool = False,
    ):
        super().__init__(
            observation_space,
            action_space,
            normalize_images=normalize_images,
            optimizer_class=optimizer_class,
            optimizer_kwargs=optimizer_kwargs,
            squash_output=False,
        )
        if not isinstance(action_space, spaces.Box):
            raise ValueError(f"ChunkedPolicy needs a Box action space, got {action_space}")
        if trunk not in TRUNKS:
            raise ValueError(f"trunk must be one of {TRUNKS}, got {trunk!r}")
        if action_head not in ACTION_HEADS:
            raise ValueError(f"action_head must be one of {ACTION_HEADS}, got {action_head!r}")
        self.layout = ObservationLayout.from_space(observation_space)
        self.trunk_type, self.action_head_type = trunk, action_head
        self.d_model, self.n_layers, self.n_heads = int(d_model), int(n_layers), int(n_heads)
        self.state_token_dim, self.mlp_hidden = int(state_token_dim), tuple(int(n) for n in mlp_hidden)
        self.n_bins, self.log_std_init = int(n_bins), float(log_std_init)
        self.action_dim = int(np.prod(action_space.shape))

        if trunk == "transformer":
            self.trunk = TransformerTrunk(self.layout, self.d_model, self.n_layers, self.n_heads, self.state_token_dim)
        else:
            self.trunk = MlpTrunk(self.layout, self.d_model, self.mlp_hidden)
        self.features_dim = self.trunk.features_dim
        self.head: ChunkHead
        if action_head == "gaussian":
            self.head = GaussianChunkHead(self.features_dim, self.action_dim, self.log_std_init)
        else:
            self.head = TokenChunkHead(self.features_dim, action_space.low, action_space.high, self.n_bins)

        self._lr_schedule = lr_schedule
        learning_rate = DEFAULT_LEARNING_RATE if lr_schedule is None else lr_schedule(1)
        self.optimizer = self.optimizer_class(self.parameters(), lr=learning_rate, **self.optimizer_kwargs)

    def _get_constructor_parameters(self) -> dict[str, Any]:
        data = super()._get_constructor_parameters()
        data.update(
            lr_schedule=self._dummy_schedule,  # as SB3: the owning algorithm restores the schedule
            trunk=self.trunk_type,
            action_head=self.action_head_type,
            d_model=self.d_model,
            n_layers=self.n_layers,
            n_heads=self.n_heads,
            state_token_dim=self.state_token_dim,
            mlp_hidden=self.mlp_hidden,
            n_bins=self.n_bins,
            log_std_init=self.log_std_init,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    # --- trunk ---------------------------------------------------------------------------

    def _hidden(self, obs: Observation | PyTorchObs) -> th.Tensor:
        """Trunk readout ``h`` with gradient (for training)."""
        state, context = self.layout.split(obs, self.device)
        return self.trunk(state, context)

    def features(self, obs: Observation | PyTorchObs) -> th.Tensor:
        """``h = f(o, l)`` with the gradient stopped, ``(N, features_dim)``.

        ``obs`` is SB3's tensor / dict of tensors, or the flat ``spaces.flatten`` form.
        """
        with th.no_grad():
            return self._hidden(obs)

    def flat_encoder(self, flat_observations: th.Tensor | np.ndarray) -> th.Tensor:
        """Progress-Field encoder: flat observations ``(N, flatdim)`` -> ``h`` (no grad).

        The result is on the input tensor's device (the policy's device for arrays).
        """
        device = flat_observations.device if isinstance(flat_observations, th.Tensor) else self.device
        return self.features(flat_observations).to(device)

    # --- actions -------------------------------------------------------------------------

    def _as_actions(self, actions: th.Tensor | np.ndarray) -> th.Tensor:
        actions = th.as_tensor(actions, device=self.device).float()
        if actions.numel() % self.action_dim != 0 or (actions.ndim > 1 and actions[0].numel() != self.action_dim):
            raise ValueError(f"actions must have {self.action_dim} values per chunk, got shape {tuple(actions.shape)}")
        return actions.reshape(-1, self.action_dim)

    def forward(
        self, obs: Observation | PyTorchObs, deterministic: bool = False, temperature: float = 1.0
    ) -> tuple[th.Tensor, th.Tensor, th.Tensor]:
        """Act at rollout time: ``(actions (N, D), log_prob (N,), h (N, features_dim) detached)``.

        ``log_prob`` is under the tempered distribution and is exactly what
        :meth:`log_prob` gives for the returned actions at the same temperature.
        Gaussian samples are not clipped (clip them before ``env.step``, as SB3 does).
        """
        h = self._hidden(obs)
        distribution = self.head.distribution(h, temperature)
        actions = self.head.mode(distribution) if deterministic else self.head.sample(distribution)
        return actions, self.head.log_prob(distribution, actions), h.detach()

    def evaluate_actions(
        self, obs: Observation | PyTorchObs, actions: th.Tensor | np.ndarray, temperature: float = 1.0
    ) -> tuple[th.Tensor, th.Tensor]:
        """``(log_prob, entropy)`` of whole chunks, each ``(N,)``, with gradient."""
        distribution = self.head.distribution(self._hidden(obs), temperature)
        return self.head.log_prob(distribution, self._as_actions(actions)), self.head.entropy(distribution)

    def log_prob(
        self, obs: Observation | PyTorchObs, actions: th.Tensor | np.ndarray, temperature: float = 1.0
    ) -> th.Tensor:
        """Log-probability of whole chunks, ``(N,)`` (sum over the chunk's dimensions)."""
        return self.evaluate_actions(obs, actions, temperature)[0]

    def imitation_loss(self, obs: Observation | PyTorchObs, actions: th.Tensor | np.ndarray) -> th.Tensor:
        """Per-sample native imitation loss ``l_policy`` (eq. offline_awbc), ``(N,)``.

        Gaussian: negative log-likelihood. Tokens: token cross-entropy summed over the chunk.
        """
        return self.head.imitation_loss(self._hidden(obs), self._as_actions(actions))

    def _predict(self, observation: PyTorchObs, deterministic: bool = False) -> th.Tensor:
        return self.forward(observation, deterministic=deterministic)[0]
