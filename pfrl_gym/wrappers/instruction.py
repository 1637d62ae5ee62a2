"""Instruction observations: state plus the task instruction as hashed word tokens.

Strings cannot travel through SB3 VecEnv buffers, so the instruction becomes a
fixed-length vector of word ids. Each lower-cased word is hashed with CRC-32 (a
hash that is stable across processes and Python versions, unlike ``hash``) into
``1 .. vocab_size - 1``; ``0`` is padding. Tasks that share words ("pick place",
"pick up") then share embedding rows in the policy.

The observation is ``Dict({"instruction": Box(int64), "state": Box})``. Dict keys
are sorted, so ``gymnasium.spaces.flatten`` gives ``[instruction ids, state]`` as
floats: that flat vector is how trajectories of such envs are stored for the
Progress Field, and :class:`pfrl_gym.algos.ChunkedPolicy` un-flattens it.
"""

from __future__ import annotations

import re
import zlib
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

__all__ = [
    "InstructionWrapper",
    "tokenize_instruction",
    "flat_observation_dim",
    "flatten_observations",
    "INSTRUCTION_KEY",
    "STATE_KEY",
    "TASK_KEY",
]

INSTRUCTION_KEY = "instruction"
STATE_KEY = "state"
TASK_KEY = "task"
_WORD = re.compile(r"[a-z0-9]+")


def tokenize_instruction(text: str, max_tokens: int = 16, vocab_size: int = 4096) -> np.ndarray:
    """Word ids of ``text``: ``(max_tokens,)`` int64, zero-padded.

    Words are the lower-cased alphanumeric runs of ``text`` (punctuation and
    hyphens split words: "pick-place" -> "pick", "place"). Each word maps to
    ``crc32(word) % (vocab_size - 1) + 1``. An instruction with more than
    ``max_tokens`` words keeps its first ``max_tokens`` words (the rest is dropped).
    """
    if not isinstance(text, str):
        raise ValueError(f"an instruction must be a str, got {type(text).__name__}: {text!r}")
    if max_tokens < 1:
        raise ValueError(f"max_tokens must be >= 1, got {max_tokens}")
    if vocab_size < 2:
        raise ValueError(f"vocab_size must be >= 2 (id 0 is padding), got {vocab_size}")
    words = _WORD.findall(text.lower())[:max_tokens]
    tokens = np.zeros(max_tokens, dtype=np.int64)
    for i, word in enumerate(words):
        tokens[i] = zlib.crc32(word.encode("utf-8")) % (vocab_size - 1) + 1
    return tokens


def flat_observation_dim(space: spaces.Space) -> int:
    """Length of ``gymnasium.spaces.flatten(space, obs)``."""
    return int(spaces.flatdim(space))


def flatten_observations(space: spaces.Space, observations: Any) -> np.ndarray:
    """Flatten a *batch* of observations (VecEnv layout) to ``(N, flatdim)`` float32.

    Row ``i`` equals ``gymnasium.spaces.flatten(space, observation_i)``: Dict
    entries in the space's key order, ``Discrete`` as one-hot, ``Box`` raveled.
    """
    if isinstance(space, spaces.Dict):
        if not isinstance(observations, dict):
            raise ValueError(f"observations of a Dict space must be a dict of arrays, got {type(observations)}")
        parts = [flatten_observations(sub, observations[key]) for key, sub in space.spaces.items()]
        return np.concatenate(parts, axis=1)
    if isinstance(space, spaces.Discrete):
        index = np.asarray(observations, dtype=np.int64).reshape(-1) - int(space.start)
        return np.eye(int(space.n), dtype=np.float32)[index]
    if isinstance(space, spaces.Box):
        array = np.asarray(observations, dtype=np.float32)
        return array.reshape(-1, int(np.prod(space.shape)))
    raise ValueError(f"flatten_observations supports Dict, Discrete and Box spaces, got {space}")


class InstructionWrapper(gym.ObservationWrapper):
    """Observation ``{"instruction": word ids, "state": original observation}``.

    :param env: env with a ``Box`` observation space.
    :param instruction: the task instruction. ``None`` reads ``env.unwrapped.instruction``
        at every reset, so multi-task envs that switch tasks get the new instruction.
    :param max_tokens: length of the id vector (longer instructions are truncated).
    :param vocab_size: number of word ids, including padding id 0.
    """

    def __init__(self, env: gym.Env, instruction: str | None = None, max_tokens: int = 16, vocab_size: int = 4096):
        super().__init__(env)
        if not isinstance(env.observation_space, spaces.Box):
            raise ValueError(
                f"InstructionWrapper needs a Box observation space, got {env.observation_space}; "
                "flatten it first (gymnasium.wrappers.FlattenObservation)."
            )
        if instruction is None and getattr(env.unwrapped, "instruction", None) is None:
            raise ValueError(
                f"{env.unwrapped} has no `instruction` attribute; pass "
                "InstructionWrapper(env, instruction='...') explicitly."
            )
        self.fixed_instruction = instruction
        self.max_tokens = int(max_tokens)
        self.vocab_size = int(vocab_size)
        self.instruction = self._current_instruction()
        self._tokens = tokenize_instruction(self.instruction, self.max_tokens, self.vocab_size)
        self.observation_space = spaces.Dict(
            {
                INSTRUCTION_KEY: spaces.Box(0, self.vocab_size - 1, (self.max_tokens,), dtype=np.int64),
                STATE_KEY: env.observation_space,
            }
        )

    def _current_instruction(self) -> str:
        if self.fixed_instruction is not None:
            return self.fixed_instruction
        return self.env.unwrapped.instruction

    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        observation, info = self.env.reset(seed=seed, options=options)
        instruction = self._current_instruction()
        if instruction != self.instruction:
            self.instruction = instruction
            self._tokens = tokenize_instruction(instruction, self.max_tokens, self.vocab_size)
        return self.observation(observation), info

    def observation(self, observation: np.ndarray) -> dict[str, np.ndarray]:
        return {INSTRUCTION_KEY: self._tokens.copy(), STATE_KEY: observation}
