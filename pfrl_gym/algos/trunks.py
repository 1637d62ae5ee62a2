"""Observation layouts and policy trunks (instruction + state -> feature ``h``).

``h`` is what METHOD.md calls ``f(o, l)``: the trunk readout that the Progress
Field reads (gradient stopped) and the action head decodes.

Observation forms a trunk accepts, all parsed by :class:`ObservationLayout`:

- ``Box``: state only;
- ``Dict({"instruction": Box(int64, (L,)), "state": Box})`` from
  :class:`pfrl_gym.wrappers.InstructionWrapper`: word ids, 0 = padding;
- ``Dict({"state": Box, "task": Discrete(n)})``: a task index, embedded as one token;

each either as SB3 passes it (a tensor, or a dict of tensors) or as the flat float
vector ``gymnasium.spaces.flatten`` makes of it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np
import torch as th
from gymnasium import spaces
from torch import nn

from pfrl_gym.wrappers.instruction import INSTRUCTION_KEY, STATE_KEY, TASK_KEY

__all__ = ["ObservationLayout", "TransformerTrunk", "MlpTrunk", "ContextEmbedding"]

Observation = th.Tensor | np.ndarray | dict[str, th.Tensor | np.ndarray]


@dataclass(frozen=True)
class ObservationLayout:
    """Where state and context (instruction ids or task index) sit in an observation.

    :param state_dim: size of the raveled state.
    :param context: ``"none"``, ``"instruction"`` or ``"task"``.
    :param context_length: number of context tokens (``max_tokens``, 1 for a task, 0 for none).
    :param num_embeddings: instruction vocabulary size, or number of tasks.
    :param task_start: ``Discrete.start`` of the task space.
    :param flat_slices: ``key -> (start, stop)`` columns of the flat vector.
    """

    state_dim: int
    context: str
    context_length: int
    num_embeddings: int
    task_start: int
    flat_slices: dict[str, tuple[int, int]]

    @classmethod
    def from_space(cls, space: spaces.Space) -> ObservationLayout:
        if isinstance(space, spaces.Box):
            dim = int(np.prod(space.shape))
            return cls(dim, "none", 0, 0, 0, {STATE_KEY: (0, dim)})
        if not isinstance(space, spaces.Dict) or STATE_KEY not in space.spaces:
            raise ValueError(
                f"ChunkedPolicy needs a Box observation space or a Dict with a '{STATE_KEY}' Box, "
                f"got {space}; wrap the env with pfrl_gym.wrappers.InstructionWrapper."
            )
        extra = sorted(set(space.spaces) - {STATE_KEY})
        if extra not in ([INSTRUCTION_KEY], [TASK_KEY]):
            raise ValueError(
                f"a Dict observation needs exactly one of '{INSTRUCTION_KEY}' or '{TASK_KEY}' beside "
                f"'{STATE_KEY}', got keys {sorted(space.spaces)}"
            )
        state_space = space.spaces[STATE_KEY]
        if not isinstance(state_space, spaces.Box):
            raise ValueError(f"the '{STATE_KEY}' entry must be a Box, got {state_space}")
        flat_slices, offset = {}, 0
        for key, sub in space.spaces.items():
            flat_slices[key] = (offset, offset + spaces.flatdim(sub))
            offset += spaces.flatdim(sub)
        state_dim = int(np.prod(state_space.shape))
        if extra == [INSTRUCTION_KEY]:
            tokens = space.spaces[INSTRUCTION_KEY]
            if not isinstance(tokens, spaces.Box) or len(tokens.shape) != 1:
                raise ValueError(f"'{INSTRUCTION_KEY}' must be a 1-D Box of word ids, got {tokens}")
            vocab_size = int(np.max(tokens.high)) + 1
            return cls(state_dim, "instruction", tokens.shape[0], vocab_size, 0, flat_slices)
        task = space.spaces[TASK_KEY]
        if not isinstance(task, spaces.Discrete):
            raise ValueError(f"'{TASK_KEY}' must be a Discrete task index, got {task}")
        return cls(state_dim, "task", 1, int(task.n), int(task.start), flat_slices)

    @property
    def flat_dim(self) -> int:
        return max(stop for _, stop in self.flat_slices.values())

    def split(self, observation: Observation, device: th.device) -> tuple[th.Tensor, th.Tensor | None]:
        """``(state (N, state_dim) float, context (N, context_length) int64 or None)``.

        A dict is read as SB3's dict of (batched) arrays; an array with a Dict
        layout is read as the flat ``gymnasium.spaces.flatten`` form.
        """
        if isinstance(observation, dict):
            return self._split_dict(observation, device)
        flat = th.as_tensor(observation, device=device)
        if flat.ndim == 1:
            flat = flat.unsqueeze(0)
        if self.context == "none":
            return flat.reshape(len(flat), self.state_dim).float(), None
        if flat.shape[-1] != self.flat_dim:
            raise ValueError(
                f"a flat observation must have {self.flat_dim} columns (gymnasium.spaces.flatdim of the "
                f"observation space), got shape {tuple(flat.shape)}"
            )
        state = self._columns(flat, STATE_KEY).float()
        if self.context == "instruction":
            context = self._columns(flat, INSTRUCTION_KEY).round().long()
        else:  # one-hot of the task index
            context = self._columns(flat, TASK_KEY).argmax(dim=1, keepdim=True)
        return state, context

    def _columns(self, flat: th.Tensor, key: str) -> th.Tensor:
        start, stop = self.flat_slices[key]
        return flat[:, start:stop]

    def _split_dict(self, observation: dict, device: th.device) -> tuple[th.Tensor, th.Tensor | None]:
        if self.context == "none":
            raise ValueError("this policy was built for a Box observation space but got a dict observation")
        state = th.as_tensor(observation[STATE_KEY], device=device).float()
        state = state.reshape(-1, self.state_dim)
        if self.context == "instruction":
            context = th.as_tensor(observation[INSTRUCTION_KEY], device=device)
            context = context.reshape(len(state), self.context_length).round().long()
            return state, context
        task = th.as_tensor(observation[TASK_KEY], device=device).reshape(len(state), -1)
        if self.num_embeddings == 1:  # a single task: index and one-hot are indistinguishable
            context = th.zeros(len(state), 1, dtype=th.long, device=device)
        elif task.shape[1] == 1:  # index form (VecEnv / SB3 buffers)
            context = task.round().long() - self.task_start
        elif task.shape[1] == self.num_embeddings:  # one-hot form (SB3 preprocess_obs)
            context = task.argmax(dim=1, keepdim=True)
        else:
            raise ValueError(f"'{TASK_KEY}' must be an index or a one-hot of size {self.num_embeddings}")
        return state, context


class ContextEmbedding(nn.Module):
    """Embeds word ids (padding 0 masked) or the task index: ``(N, L, dim)`` and a keep-mask ``(N, L)``."""

    def __init__(self, layout: ObservationLayout, dim: int):
        super().__init__()
        self.is_instruction = layout.context == "instruction"
        padding_idx = 0 if self.is_instruction else None
        self.embedding = nn.Embedding(layout.num_embeddings, dim, padding_idx=padding_idx)

    def forward(self, context: th.Tensor) -> tuple[th.Tensor, th.Tensor]:
        if self.is_instruction:
            # Drop trailing all-padding columns: masked keys change nothing, they only cost time.
            used_columns = (context != 0).any(dim=0)
            positions = th.arange(1, context.shape[1] + 1, device=context.device)
            context = context[:, : int((used_columns * positions).max())]
            return self.embedding(context), context != 0
        return self.embedding(context), th.ones_like(context, dtype=th.bool)

    def pooled(self, context: th.Tensor) -> th.Tensor:
        """``(N, dim)``: the mean embedding of each row's tokens, padding left out (zeros if all padding).

        One fused ``embedding_bag`` over the same table: the masked mean of :meth:`forward`'s
        output, without its ``(N, L, dim)`` intermediate (about 0.3 ms of a 10 ms BC step).
        """
        weight, padding_idx = self.embedding.weight, self.embedding.padding_idx
        return nn.functional.embedding_bag(context, weight, mode="mean", padding_idx=padding_idx)


class TransformerTrunk(nn.Module):
    """Pre-LN transformer encoder over ``[readout, context tokens, state tokens]``.

    The state vector is zero-padded and cut into groups of ``state_token_dim``
    values; group ``g`` has its own linear projection (its bias doubles as the
    group's position embedding). Context tokens get a learned position embedding.
    ``h`` is the final-LayerNormed hidden state of the learned readout token.
    """

    def __init__(self, layout: ObservationLayout, d_model: int, n_layers: int, n_heads: int, state_token_dim: int):
        super().__init__()
        if d_model % n_heads != 0:
            raise ValueError(f"d_model ({d_model}) must be divisible by n_heads ({n_heads})")
        if state_token_dim < 1:
            raise ValueError(f"state_token_dim must be >= 1, got {state_token_dim}")
        self.state_dim = layout.state_dim
        self.state_token_dim = int(state_token_dim)
        self.n_state_tokens = math.ceil(layout.state_dim / state_token_dim)
        bound = 1.0 / math.sqrt(state_token_dim)
        self.state_weight = nn.Parameter(
            th.empty(self.n_state_tokens, state_token_dim, d_model).uniform_(-bound, bound)
        )
        self.state_bias = nn.Parameter(th.empty(self.n_state_tokens, d_model).uniform_(-bound, bound))
        self.readout = nn.Parameter(th.randn(1, 1, d_model) * 0.02)
        self.context = ContextEmbedding(layout, d_model) if layout.context != "none" else None
        self.context_position = nn.Parameter(th.randn(max(layout.context_length, 1), d_model) * 0.02)
        layer = nn.TransformerEncoderLayer(
            d_model, n_heads, dim_feedforward=4 * d_model, dropout=0.0, activation="gelu",
            batch_first=True, norm_first=True,
        )  # fmt: skip
        self.encoder = nn.TransformerEncoder(layer, n_layers, enable_nested_tensor=False)
        self.final_norm = nn.LayerNorm(d_model)
        self.features_dim = int(d_model)

    def _state_tokens(self, state: th.Tensor) -> th.Tensor:
        padding = self.n_state_tokens * self.state_token_dim - self.state_dim
        groups = nn.functional.pad(state, (0, padding)).view(len(state), self.n_state_tokens, -1)
        return th.einsum("ngk,gkd->ngd", groups, self.state_weight) + self.state_bias

    def forward(self, state: th.Tensor, context: th.Tensor | None) -> th.Tensor:
        batch = len(state)
        tokens = [self.readout.expand(batch, -1, -1)]
        keep = [th.ones(batch, 1, dtype=th.bool, device=state.device)]
        if self.context is not None and context is not None:
            embedded, mask = self.context(context)
            tokens.append(embedded + self.context_position[: embedded.shape[1]])
            keep.append(mask)
        tokens.append(self._state_tokens(state))
        keep.append(th.ones(batch, self.n_state_tokens, dtype=th.bool, device=state.device))
        hidden = self.encoder(th.cat(tokens, dim=1), src_key_padding_mask=~th.cat(keep, dim=1))
        return self.final_norm(hidden[:, 0])


class MlpTrunk(nn.Module):
    """MLP on ``[state, mean word embedding (or task embedding)]``; ``h`` is the last hidden layer.

    :param task_input_layers: tasks that get first-layer weights of their own, ``W + dW_k``
        on the state (``dW_k`` starts at zero); a row's task comes from :meth:`forward`'s
        ``task`` (``-1``: the shared ``W`` only). 0: every task shares the first layer.
    """

    def __init__(
        self, layout: ObservationLayout, embed_dim: int, hidden_sizes: Sequence[int], task_input_layers: int = 0
    ):
        super().__init__()
        if len(hidden_sizes) == 0:
            raise ValueError("mlp_hidden needs at least one layer size")
        self.context = ContextEmbedding(layout, embed_dim) if layout.context != "none" else None
        layers: list[nn.Module] = []
        size = layout.state_dim + (embed_dim if self.context is not None else 0)
        for hidden in hidden_sizes:
            layers += [nn.Linear(size, hidden), nn.ReLU()]
            size = hidden
        self.net = nn.Sequential(*layers)
        self.features_dim = int(size)
        self.task_input = (
            nn.Parameter(th.zeros(int(task_input_layers), layout.state_dim, int(hidden_sizes[0])))
            if task_input_layers
            else None
        )

    def forward(self, state: th.Tensor, context: th.Tensor | None, task: th.Tensor | None = None) -> th.Tensor:
        inputs = [state]
        if self.context is not None and context is not None:
            inputs.append(self.context.pooled(context))
        x = th.cat(inputs, dim=1)
        if self.task_input is None or task is None:
            return self.net(x)
        return self.net[1:](self.net[0](x) + self._task_input(state, task))

    def _task_input(self, state: th.Tensor, task: th.Tensor) -> th.Tensor:
        """``state @ dW_task`` of each row, ``(N, hidden)``; zero for ``task == -1``.

        One matmul against every task's ``dW`` side by side, then each row's slice: on a
        256-row batch it is cheaper than gathering a ``(D, hidden)`` matrix per row.
        """
        n_tasks, state_dim, hidden = self.task_input.shape
        every = state @ self.task_input.permute(1, 0, 2).reshape(state_dim, n_tasks * hidden)
        rows = every.view(len(state), n_tasks, hidden)[th.arange(len(state), device=state.device), task.clamp(min=0)]
        return rows * (task >= 0).unsqueeze(1).to(rows.dtype)
