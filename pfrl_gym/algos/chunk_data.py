"""Step-level expert episodes -> chunk-level imitation samples ``(o_t, a_{t:t+H-1})``.

A chunk starts every ``H`` steps (``t = 0, H, 2H, ...``), matching what an agent on
:class:`pfrl_gym.wrappers.ActionChunkWrapper` sees. The last chunk of an episode
that ends mid-chunk is padded by repeating its last action (those actions are never
executed: the chunked env stops at termination).
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from pfrl_gym.envs.experts import make_expert
from pfrl_gym.wrappers.instruction import InstructionWrapper

__all__ = ["chunk_actions", "collect_expert_chunks"]


def chunk_actions(actions: np.ndarray, chunk_size: int) -> np.ndarray:
    """``(T, A)`` step actions -> ``(ceil(T / H), H * A)`` chunks, the last padded with its final action."""
    actions = np.asarray(actions, dtype=np.float32)
    if actions.ndim != 2 or len(actions) == 0:
        raise ValueError(f"actions must have shape (T, A) with T >= 1, got {actions.shape}")
    if chunk_size < 1:
        raise ValueError(f"chunk_size must be >= 1, got {chunk_size}")
    n_chunks = -(-len(actions) // chunk_size)
    padding = n_chunks * chunk_size - len(actions)
    padded = np.concatenate([actions, np.repeat(actions[-1:], padding, axis=0)])
    return padded.reshape(n_chunks, chunk_size * actions.shape[1])


def collect_expert_chunks(
    env_id: str, n_episodes: int, chunk_size: int, noise: float = 0.0, seed: int = 0, instruction: bool = True
) -> tuple[dict[str, np.ndarray] | np.ndarray, np.ndarray, float]:
    """Roll out the registered scripted expert and cut its episodes into chunk samples.

    :param instruction: give observations as :class:`InstructionWrapper` dicts (else raw states).
    :return: ``(observations, action chunks (N, H * A), expert success rate)``; observations
        are batched like a VecEnv's (a dict of ``(N, ...)`` arrays for the instruction form).
    """
    env = gym.make(env_id)
    to_policy = InstructionWrapper(env).observation if instruction else (lambda obs: obs)
    expert = make_expert(env, noise=noise, seed=seed)
    starts: list = []
    chunks: list[np.ndarray] = []
    successes = 0
    for episode in range(n_episodes):
        observation, info = env.reset(seed=seed + episode)
        expert.reset(observation, info)
        observations, actions, done = [observation], [], False
        while not done:
            action = expert.act(observation)
            observation, _, terminated, truncated, info = env.step(action)
            observations.append(observation)
            actions.append(action)
            done = terminated or truncated
        successes += bool(info.get("is_success", False))
        starts += [to_policy(obs) for obs in observations[:-1:chunk_size]]
        chunks.append(chunk_actions(np.stack(actions), chunk_size))
    env.close()
    if instruction:
        stacked = {key: np.stack([obs[key] for obs in starts]) for key in starts[0]}
    else:
        stacked = np.stack(starts)
    return stacked, np.concatenate(chunks), successes / n_episodes
