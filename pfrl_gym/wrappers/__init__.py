"""Gymnasium and SB3 wrappers: progress rewards, action chunks, instruction observations."""

from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
from pfrl_gym.wrappers.instruction import (
    InstructionWrapper,
    flat_observation_dim,
    flatten_observations,
    tokenize_instruction,
)
from pfrl_gym.wrappers.progress_replay import ProgressReplayBuffer
from pfrl_gym.wrappers.progress_reward import ProgressRewardWrapper, ProgressShaper
from pfrl_gym.wrappers.progress_vec import ProgressRewardVecWrapper
from pfrl_gym.wrappers.success import SUCCESS_KEYS, read_success

__all__ = [
    "SUCCESS_KEYS",
    "ActionChunkWrapper",
    "InstructionWrapper",
    "ProgressReplayBuffer",
    "ProgressRewardVecWrapper",
    "ProgressRewardWrapper",
    "ProgressShaper",
    "flat_observation_dim",
    "flatten_observations",
    "read_success",
    "tokenize_instruction",
]
