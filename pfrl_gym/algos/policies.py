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

from pfrl_gym.algos.heads import LOG_STD_MAX, LOG_STD_MIN, ChunkHead, GaussianChunkHead, TokenChunkHead
from pfrl_gym.algos.trunks import MlpTrunk, Observation, ObservationLayout, TransformerTrunk

__all__ = ["ChunkedPolicy", "DEFAULT_ACTION_HEAD", "DEFAULT_LEARNING_RATE", "update_policy_learning_rate"]

# Chosen by measurement (benchmarks/bench_policy_heads.py -> benchmarks/policy_heads.md): on BC from
# 100 noisy PointReach demos the Gaussian head succeeded 1.00 (both trunks, deterministic and sampled) vs
# 0.72-0.82 deterministic for 256-bin tokens, and was no slower per gradient step.
DEFAULT_ACTION_HEAD = "gaussian"
DEFAULT_LEARNING_RATE = 3e-4
#: marks an optimiser parameter group whose learning rate the schedule does not set
FIXED_LR_KEY = "fixed_lr"
TRUNKS = ("transformer", "mlp")
ACTION_HEADS = ("gaussian", "tokens")
#: floor of the state std a normalised input is divided by: Meta-World keeps 14 of its 39 numbers
#: constant over a task's demonstrations, and a tiny std would blow any change of them up
STATE_STD_FLOOR = 1e-2
#: clip of normalised state inputs (SB3's VecNormalize clips at 10 too)
NORMALIZED_STATE_CLIP = 10.0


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
    :param log_std_init: initial log-std of the Gaussian head (in units of the data's action std
        once :meth:`fit_data_statistics` has run).
    :param per_task_statistics: standardise the states of each task (each distinct instruction or
        task index of the data) by that task's own statistics, states of a context the data did
        not hold by the pooled ones. One multi-task policy then sees each task's inputs at its own
        scale: on MT10 the pooled statistics spread reach-v3's goal positions over a sliver of
        the input range (benchmarks/imitation.md).
    :param task_input_layers: give each of up to this many tasks of the data (the distinct
        instructions or task indices :meth:`fit_data_statistics` sees) first-layer weights of its
        own on the state, added to the shared ones (MLP trunk only; 0: none). The tasks of a
        multi-task dataset then stop sharing one input layer: on MT10 with its ten tasks that
        lifted reach-v3 (benchmarks/imitation.md). A task the data did not hold uses the
        shared weights only.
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
        per_task_statistics: bool = False,
        task_input_layers: int = 0,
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
        self.per_task_statistics = bool(per_task_statistics)
        if isinstance(task_input_layers, bool) or int(task_input_layers) != task_input_layers or task_input_layers < 0:
            raise ValueError(f"task_input_layers must be a non-negative int, got {task_input_layers!r}")
        self.task_input_layers = int(task_input_layers)
        if self.task_input_layers and (trunk != "mlp" or self.layout.context == "none"):
            raise ValueError(
                "task_input_layers needs the MLP trunk and observations that name their task (an "
                f"instruction or a task index); got trunk={trunk!r} and {self.layout.context!r} context"
            )
        self.action_dim = int(np.prod(action_space.shape))

        if trunk == "transformer":
            self.trunk = TransformerTrunk(self.layout, self.d_model, self.n_layers, self.n_heads, self.state_token_dim)
        else:
            self.trunk = MlpTrunk(self.layout, self.d_model, self.mlp_hidden, self.task_input_layers)
        self.features_dim = self.trunk.features_dim
        self.head: ChunkHead
        if action_head == "gaussian":
            self.head = GaussianChunkHead(self.features_dim, self.action_dim, self.log_std_init)
        else:
            self.head = TokenChunkHead(self.features_dim, action_space.low, action_space.high, self.n_bins)

        # Input normalisation (identity until fit_data_statistics): buffers, so saved with the policy
        self.register_buffer("state_loc", th.zeros(self.layout.state_dim))
        self.register_buffer("state_scale", th.ones(self.layout.state_dim))
        # per_task_statistics / task_input_layers: one row per context of the data (none until fit_data_statistics)
        self.register_buffer("task_contexts", th.zeros(0, self.layout.context_length, dtype=th.long))
        self.register_buffer("task_state_loc", th.zeros(0, self.layout.state_dim))
        self.register_buffer("task_state_scale", th.ones(0, self.layout.state_dim))

        self._lr_schedule = lr_schedule
        self.optimizer = self._make_optimizer()

    def _make_optimizer(self, log_std_learning_rate: float | None = None) -> th.optim.Optimizer:
        """The policy's optimiser; with ``log_std_learning_rate`` the Gaussian log-std in a group of its own."""
        learning_rate = DEFAULT_LEARNING_RATE if self._lr_schedule is None else self._lr_schedule(1)
        optimizer_kwargs = dict(self.optimizer_kwargs)
        if self.optimizer_class in (th.optim.Adam, th.optim.AdamW) and "foreach" not in optimizer_kwargs:
            # the fused kernel: 4x faster than foreach on one CPU core (0.7 vs 2.8 ms per step with
            # the 4096-word embedding table), and torch would pick a per-parameter loop on CPU
            optimizer_kwargs.setdefault("fused", True)
        if log_std_learning_rate is None or not isinstance(self.head, GaussianChunkHead):
            return self.optimizer_class(self.parameters(), lr=learning_rate, **optimizer_kwargs)
        log_std = self.head.log_std
        groups = [
            {"params": [p for p in self.parameters() if p is not log_std]},
            # no weight decay: AdamW's would pull log-std toward 0, i.e. toward the data's action std
            {"params": [log_std], "lr": log_std_learning_rate, FIXED_LR_KEY: True, "weight_decay": 0.0},
        ]
        return self.optimizer_class(groups, lr=learning_rate, **optimizer_kwargs)

    def set_log_std_learning_rate(self, learning_rate: float | None) -> None:
        """Give the Gaussian log-std a learning rate of its own (``None``: the policy's; a no-op for tokens).

        Rebuilds the optimiser, so call it before the first step (its moments start afresh).
        :func:`update_policy_learning_rate` then leaves that group's rate alone when the schedule moves.
        """
        if learning_rate is not None and not learning_rate > 0:
            raise ValueError(f"log_std_learning_rate must be positive (or None), got {learning_rate!r}")
        self.optimizer = self._make_optimizer(learning_rate)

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
            per_task_statistics=self.per_task_statistics,
            task_input_layers=self.task_input_layers,
            optimizer_class=self.optimizer_class,
            optimizer_kwargs=self.optimizer_kwargs,
        )
        return data

    # --- data statistics -----------------------------------------------------------------

    def fit_data_statistics(self, flat_observations: np.ndarray, action_chunks: np.ndarray | None = None) -> None:
        """Normalise inputs (and Gaussian action units) by the statistics of the training data.

        States are standardised per dimension, ``clip((s - mean) / max(std, STATE_STD_FLOOR), +-10)``,
        in every forward; the Gaussian head predicts in units of the chunk dimensions' mean and std
        (its distribution stays over env actions). The statistics are buffers: they are saved with
        the policy, so a loaded policy acts the same, and online fine-tuning keeps those of its
        imitation data. The token head's bins are fixed by the action bounds, so it keeps env units.

        :param flat_observations: ``(N, flatdim)`` training observations (``spaces.flatten`` form).
        :param action_chunks: ``(N, H * A)`` the chunks imitated from them.
        """
        states, context = self.layout.split(np.asarray(flat_observations, dtype=np.float32), th.device("cpu"))
        if len(states) < 2:
            raise ValueError("data statistics need at least 2 observations")
        if not th.isfinite(states).all():
            raise ValueError("training observations hold NaN or inf: clean the dataset before training")
        self.state_loc.copy_(states.mean(dim=0))
        self.state_scale.copy_(states.std(dim=0).clamp(min=STATE_STD_FLOOR))
        if (self.per_task_statistics or self.task_input_layers) and context is not None:
            contexts, task_of_row = th.unique(context, dim=0, return_inverse=True)
            if self.task_input_layers and len(contexts) > self.task_input_layers:
                raise ValueError(
                    f"the training data holds {len(contexts)} tasks but the policy has task_input_layers="
                    f"{self.task_input_layers}: set it to at least {len(contexts)}"
                )
            self.task_contexts = contexts.to(self.device)
        if self.per_task_statistics and context is not None:
            loc, scale = [], []
            for k in range(len(contexts)):
                rows = states[task_of_row == k]
                loc.append(rows.mean(dim=0))
                # a task seen in one observation only keeps the pooled spread
                scale.append(rows.std(dim=0).clamp(min=STATE_STD_FLOOR) if len(rows) > 1 else self.state_scale)
            self.task_state_loc = th.stack(loc).to(self.device)
            self.task_state_scale = th.stack(scale).to(self.device)
        if action_chunks is not None and isinstance(self.head, GaussianChunkHead):
            chunks = th.as_tensor(np.asarray(action_chunks, dtype=np.float32)).reshape(-1, self.action_dim)
            span = th.as_tensor(self.action_space.high - self.action_space.low, dtype=th.float32).reshape(-1)
            # floor: a dimension the demos never move (a held gripper) still gets a usable unit
            floor = th.where(th.isfinite(span), 0.05 * span, th.ones_like(span)).clamp(min=1e-3)
            loc, scale = chunks.mean(dim=0), th.maximum(chunks.std(dim=0), floor)
            self.head.set_action_statistics(loc.to(self.device), scale.to(self.device))

    def calibrate_std(self, flat_observations: np.ndarray, action_chunks: np.ndarray) -> None:
        """Set the Gaussian log-std to the spread of ``action_chunks`` around the current mean.

        The maximum-likelihood state-independent std given the mean, so sampled rollouts
        are as noisy as the data they imitate (issue #15: the learned log-std left BC at
        about twice the demos' spread). A no-op for the token head.
        """
        if not isinstance(self.head, GaussianChunkHead):
            return
        h = self.features(flat_observations)
        log_std = self.head.residual_log_std(h, self._as_actions(action_chunks))
        with th.no_grad():
            self.head.log_std.copy_(log_std.clamp(LOG_STD_MIN, LOG_STD_MAX))

    def action_std(self) -> th.Tensor | None:
        """The Gaussian head's std per chunk dimension in env units (``None`` for tokens)."""
        if not isinstance(self.head, GaussianChunkHead):
            return None
        with th.no_grad():
            return self.head.log_std.clamp(LOG_STD_MIN, LOG_STD_MAX).exp() * self.head.action_scale

    # --- trunk ---------------------------------------------------------------------------

    def _hidden(self, obs: Observation | PyTorchObs) -> th.Tensor:
        """Trunk readout ``h`` with gradient (for training), from normalised states."""
        state, context = self.layout.split(obs, self.device)
        task = self._task_rows(context)
        loc, scale = self._state_statistics(task)
        state = ((state - loc) / scale).clamp(-NORMALIZED_STATE_CLIP, NORMALIZED_STATE_CLIP)
        if self.task_input_layers:
            return self.trunk(state, context, task)
        return self.trunk(state, context)

    def _task_rows(self, context: th.Tensor | None) -> th.Tensor | None:
        """Each row's task among the data's (``task_contexts``), ``-1`` for a task it did not hold;
        ``None`` when no tasks were fitted."""
        if context is None or len(self.task_contexts) == 0:
            return None
        matches = (context[:, None, :] == self.task_contexts[None]).all(dim=2)  # (N, tasks)
        return th.where(matches.any(dim=1), matches.float().argmax(dim=1), -1)

    def _state_statistics(self, task: th.Tensor | None) -> tuple[th.Tensor, th.Tensor]:
        """``(loc, scale)`` the states are standardised by: per row's task, or pooled."""
        if task is None or len(self.task_state_loc) == 0:
            return self.state_loc, self.state_scale
        known, rows = (task >= 0).unsqueeze(1), task.clamp(min=0)
        loc = th.where(known, self.task_state_loc[rows], self.state_loc)
        scale = th.where(known, self.task_state_scale[rows], self.state_scale)
        return loc, scale

    def _load_from_state_dict(self, state_dict: dict[str, th.Tensor], prefix: str, *args: Any, **kwargs: Any) -> None:
        # the per-task statistics have one row per task of the data they were fitted to
        for name in ("task_contexts", "task_state_loc", "task_state_scale"):
            saved = state_dict.get(prefix + name)
            if saved is None:  # saved before per_task_statistics existed: none fitted
                state_dict[prefix + name] = getattr(self, name)[:0]
            else:
                setattr(self, name, th.empty_like(saved, device=getattr(self, name).device))
        super()._load_from_state_dict(state_dict, prefix, *args, **kwargs)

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


def update_policy_learning_rate(optimizer: th.optim.Optimizer, learning_rate: float) -> None:
    """Set ``learning_rate`` on every parameter group but those with a rate of their own.

    SB3's ``update_learning_rate`` with one exception: a group marked by
    :meth:`ChunkedPolicy.set_log_std_learning_rate` keeps its rate.
    """
    for group in optimizer.param_groups:
        if not group.get(FIXED_LR_KEY, False):
            group["lr"] = learning_rate
