"""Pieces shared by PF-AWR and PF-GRPO: policy-side observations, the field they train, its diagnostics."""

from __future__ import annotations

import os
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from gymnasium import spaces

from pfrl_gym.algos.trunks import ObservationLayout
from pfrl_gym.data.demos import load_demos
from pfrl_gym.data.trajectory import Trajectory
from pfrl_gym.progress import ProgressField, value_order_correlation
from pfrl_gym.wrappers.instruction import INSTRUCTION_KEY, flatten_observations, tokenize_instruction

__all__ = [
    "FEATURE_SOURCES",
    "RawFeatures",
    "as_policy_trajectory",
    "chunk_geometry",
    "load_trajectories",
    "make_field",
    "progress_diagnostics",
]

#: what the Progress Field reads: the policy trunk's readout ``h`` (stop-gradient) or the flat observation
FEATURE_SOURCES = ("policy", "raw")


class RawFeatures:
    """The field's encoder for ``features="raw"``: the flat observation, word ids scaled into ``[0, 1)``.

    A flattened instruction observation holds word ids (up to ``vocab_size - 1``, i.e.
    thousands) beside a state of order one. Read as they are, the constant ids dominate
    the first layer of the field head and the state hardly moves its input (measured on
    PointReach: the field stayed collapsed, ``A_prog = -1`` everywhere, for the first 250
    updates). Dividing the ids by the vocabulary size keeps instructions apart and the
    state visible. Other layouts (a state Box, a one-hot task) pass through unchanged.

    :param observation_space: the policy's observation space.
    """

    def __init__(self, observation_space: spaces.Space):
        layout = ObservationLayout.from_space(observation_space)
        self.columns: slice | None = None
        self.scale = 1.0
        if layout.context == "instruction":
            self.columns = slice(*layout.flat_slices[INSTRUCTION_KEY])
            self.scale = 1.0 / layout.num_embeddings

    def __call__(self, flat_observations: th.Tensor | np.ndarray) -> th.Tensor:
        features = th.as_tensor(flat_observations, dtype=th.float32)
        if self.columns is None:
            return features
        features = features.clone()
        features[:, self.columns] *= self.scale
        return features


def chunk_geometry(action_space: spaces.Box, step_action_dim: int) -> int:
    """``H`` from a chunk action space ``Box(H * A)`` and the env's per-step action size ``A``."""
    chunk_dim = int(np.prod(action_space.shape))
    if step_action_dim <= 0 or chunk_dim % step_action_dim:
        raise ValueError(
            f"the policy's action space has {chunk_dim} values, not a whole number of {step_action_dim}-d env "
            "actions: wrap the env in ActionChunkWrapper(env, chunk_size) with the dataset's env"
        )
    return chunk_dim // step_action_dim


def as_policy_trajectory(trajectory: Trajectory, observation_space: spaces.Space) -> Trajectory:
    """A raw-state trajectory in the policy's flat observation layout (``spaces.flatten`` of its space).

    For an :class:`~pfrl_gym.wrappers.InstructionWrapper` space the instruction's word ids are
    put in front of every state, exactly as the wrapper and ``flatten_observations`` do.
    """
    states = trajectory.observations
    if isinstance(observation_space, spaces.Dict) and "instruction" in observation_space.spaces:
        state_space = observation_space["state"]
        if trajectory.instruction is None:
            raise ValueError("the policy reads instructions, but a trajectory has none: collect it with collect_demos")
        words = observation_space["instruction"]
        tokens = tokenize_instruction(trajectory.instruction, words.shape[0], int(words.high.max()) + 1)
        batch = {"instruction": np.tile(tokens, (len(states), 1)), "state": states}
    elif isinstance(observation_space, spaces.Box):
        state_space, batch = observation_space, states
    else:
        raise ValueError(f"unsupported policy observation space {observation_space}")
    if state_space.shape != states.shape[1:]:
        raise ValueError(
            f"dataset observations have shape {states.shape[1:]}, but the env's state space is {state_space.shape}: "
            "the dataset was collected on a different env"
        )
    flat = flatten_observations(observation_space, batch)
    return Trajectory(
        flat, trajectory.success, trajectory.task, trajectory.actions, trajectory.instruction, trajectory.info
    )


def load_trajectories(dataset: str | os.PathLike | Sequence[Trajectory]) -> list[Trajectory]:
    """A Minari dataset (path or id) or an in-memory list, as trajectories."""
    if isinstance(dataset, str | os.PathLike):
        return load_demos(Path(dataset) if Path(dataset).exists() else str(dataset))
    trajectories = list(dataset)
    if not trajectories or not all(isinstance(t, Trajectory) for t in trajectories):
        raise ValueError("dataset must be a Minari dataset path/id or a non-empty list of Trajectory")
    return trajectories


def make_field(
    features: str,
    feature_dim: int,
    observation_dim: int,
    chunk_size: int,
    action_dim: int,
    device: th.device,
    seed: int | None,
    field_kwargs: dict[str, Any] | None,
) -> ProgressField:
    """The Progress Field an algorithm trains, reading ``features`` (:data:`FEATURE_SOURCES`)."""
    if features not in FEATURE_SOURCES:
        raise ValueError(f"features must be one of {FEATURE_SOURCES}, got {features!r}")
    kwargs = dict(field_kwargs or {})
    kwargs.setdefault("seed", 0 if seed is None else seed)
    return ProgressField(
        feature_dim=feature_dim if features == "policy" else observation_dim,
        chunk_size=chunk_size,
        observation_dim=observation_dim,
        action_dim=action_dim,
        device=device,
        **kwargs,
    )


def progress_diagnostics(
    field: ProgressField,
    trajectories: Sequence[Trajectory],
    encoder,
    prefix: str = "progress",
    values: Sequence[np.ndarray | None] | None = None,
) -> dict[str, float]:
    """Mean value-order correlation of the field on successful and on failed trajectories.

    :param values: ``field.trajectory_values(trajectories, encoder)`` when the caller has
        them already (PF-GRPO scores the same rollouts): skips a second forward.
    """
    if values is None:
        values = field.trajectory_values(trajectories, encoder)
    metrics: dict[str, float] = {}
    for label, wanted in (("voc_success", True), ("voc_failure", False)):
        chosen = [v for t, v in zip(trajectories, values, strict=True) if t.success == wanted and v is not None]
        if chosen:
            metrics[f"{prefix}/{label}"] = float(np.mean([value_order_correlation(v) for v in chosen]))
    return metrics
