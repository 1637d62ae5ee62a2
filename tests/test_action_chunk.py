"""Wrappers that shape what the chunked policy sees: ActionChunkWrapper and instruction observations."""

from __future__ import annotations

import zlib

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import EvalCallback
from stable_baselines3.common.env_checker import check_env
from stable_baselines3.common.monitor import Monitor
from stable_baselines3.common.vec_env import DummyVecEnv, SubprocVecEnv

import pfrl_gym  # noqa: F401  (registers env ids)
from pfrl_gym.envs.point_reach import PointReachExpert
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
from pfrl_gym.wrappers.instruction import (
    InstructionWrapper,
    flat_observation_dim,
    flatten_observations,
    tokenize_instruction,
)

ENV_ID = "pfrl_gym/PointReach-v0"


class CountingEnv(gym.Env):
    """Reward = first action value; terminates after ``length`` steps; Meta-World-style ``success`` float."""

    def __init__(self, length: int = 5, success_step: int | None = None):
        self.observation_space = spaces.Box(-np.inf, np.inf, (1,), np.float32)
        self.action_space = spaces.Box(np.array([-10.0, 0.0], np.float32), np.array([10.0, 1.0], np.float32))
        self.length, self.success_step, self.t = length, success_step, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t = 0
        return np.zeros(1, np.float32), {}

    def step(self, action):
        self.t += 1
        info = {"success": float(self.t == self.success_step), "t": self.t}
        return np.full(1, self.t, np.float32), float(action[0]), self.t >= self.length, False, info


def planned_expert_chunk(observation: np.ndarray, chunk_size: int, step_size: float = 0.1) -> np.ndarray:
    """The expert's next ``chunk_size`` actions, planned through PointReach's (deterministic) dynamics."""
    expert = PointReachExpert(gym.make(ENV_ID))
    position, goal = observation[:2].copy(), observation[2:]
    actions = []
    for _ in range(chunk_size):
        action = expert.act(np.concatenate([position, goal]))
        position = np.clip(position + step_size * action, -1.0, 1.0)
        actions.append(action)
    return np.concatenate(actions)


def expert_episode_length(seed: int) -> int:
    env = gym.make(ENV_ID)
    observation, _ = env.reset(seed=seed)
    expert, steps, done = PointReachExpert(env), 0, False
    while not done:
        observation, _, terminated, truncated, _ = env.step(expert.act(observation))
        steps, done = steps + 1, terminated or truncated
    return steps


def test_action_space_is_the_tiled_inner_box():
    env = ActionChunkWrapper(CountingEnv(), chunk_size=3)
    assert env.action_space.shape == (6,)
    np.testing.assert_array_equal(env.action_space.low, [-10, 0, -10, 0, -10, 0])
    np.testing.assert_array_equal(env.action_space.high, [10, 1, 10, 1, 10, 1])
    assert env.observation_space == CountingEnv().observation_space
    assert env.single_action_dim == 2


def test_rewards_are_summed_and_actions_run_in_order():
    env = ActionChunkWrapper(CountingEnv(length=10), chunk_size=3)
    env.reset(seed=0)
    observation, reward, terminated, truncated, info = env.step(np.array([1, 0, 2, 0, 4, 0], np.float32))
    assert reward == pytest.approx(7.0)
    assert info["chunk_steps"] == 3 and info["t"] == 3
    assert observation[0] == 3.0 and not terminated and not truncated


def test_chunk_stops_early_at_termination():
    env = ActionChunkWrapper(CountingEnv(length=4), chunk_size=3)
    env.reset(seed=0)
    env.step(np.ones(6, np.float32))
    observation, reward, terminated, _, info = env.step(np.array([1, 0, 100, 0, 100, 0], np.float32))
    assert terminated and info["chunk_steps"] == 1
    assert reward == pytest.approx(1.0) and observation[0] == 4.0


def test_success_is_true_if_any_step_succeeded():
    env = ActionChunkWrapper(CountingEnv(length=10, success_step=2), chunk_size=3)
    env.reset(seed=0)
    *_, info = env.step(np.zeros(6, np.float32))
    assert info["success"] == 0.0  # the last step's own info is kept
    assert info["is_success"] is True
    *_, info = env.step(np.zeros(6, np.float32))
    assert info["is_success"] is False


def test_success_entry_is_left_out_without_a_success_signal_and_a_named_key_is_required():
    env = ActionChunkWrapper(gym.make("Pendulum-v1"), chunk_size=2)  # reports no success at all
    env.reset(seed=0)
    *_, info = env.step(np.zeros(2, np.float32))
    assert "is_success" not in info and info["chunk_steps"] == 2
    named = ActionChunkWrapper(CountingEnv(), chunk_size=2, success_key="goal_reached")
    named.reset()
    with pytest.raises(ValueError, match="goal_reached"):
        named.step(np.zeros(4, np.float32))


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_point_reach_chunks_replay_the_expert_and_stop_mid_chunk(seed):
    chunk_size = 8
    env = ActionChunkWrapper(gym.make(ENV_ID), chunk_size=chunk_size)
    observation, _ = env.reset(seed=seed)
    steps, done, info = 0, False, {}
    while not done:
        observation, reward, terminated, truncated, info = env.step(planned_expert_chunk(observation, chunk_size))
        steps += info["chunk_steps"]
        done = terminated or truncated
    expected_steps = expert_episode_length(seed)
    assert terminated and info["is_success"] and reward == 1.0
    assert steps == expected_steps
    assert info["chunk_steps"] == (expected_steps - 1) % chunk_size + 1
    assert np.linalg.norm(observation[:2] - observation[2:]) < env.unwrapped.success_radius


def test_truncation_counts_env_steps():
    env = ActionChunkWrapper(gym.make(ENV_ID), chunk_size=4)
    env.reset(seed=0)
    total, truncated = 0, False
    while not truncated:  # zero actions never reach the goal: the 50-step limit truncates
        _, _, terminated, truncated, info = env.step(np.zeros(8, np.float32))
        total += info["chunk_steps"]
        assert not terminated
    assert total == 50 and info["chunk_steps"] == 2 and info["is_success"] is False


def test_bad_arguments_raise_value_errors():
    with pytest.raises(ValueError, match="chunk_size"):
        ActionChunkWrapper(CountingEnv(), chunk_size=0)
    with pytest.raises(ValueError, match="Box action space"):
        ActionChunkWrapper(gym.make("CartPole-v1"), chunk_size=2)
    env = ActionChunkWrapper(CountingEnv(), chunk_size=2)
    env.reset()
    with pytest.raises(ValueError, match="4 values"):
        env.step(np.zeros(3, np.float32))


def test_check_env_passes_with_and_without_instructions():
    check_env(ActionChunkWrapper(gym.make(ENV_ID), chunk_size=4), warn=True)
    check_env(InstructionWrapper(ActionChunkWrapper(gym.make(ENV_ID), chunk_size=4)), warn=True)


def test_dummy_vec_env_auto_resets_after_a_chunk_that_ends_the_episode():
    vec_env = DummyVecEnv([lambda: ActionChunkWrapper(CountingEnv(length=3), chunk_size=2)] * 2)
    vec_env.reset()
    vec_env.step(np.ones((2, 4), np.float32))
    _, rewards, dones, infos = vec_env.step(np.ones((2, 4), np.float32))
    np.testing.assert_allclose(rewards, [1.0, 1.0])
    assert dones.all() and all(info["chunk_steps"] == 1 for info in infos)
    assert all(info["terminal_observation"][0] == 3.0 for info in infos)


def test_subproc_vec_env_runs_chunks():
    factory = lambda: InstructionWrapper(ActionChunkWrapper(gym.make(ENV_ID), chunk_size=4))  # noqa: E731
    vec_env = SubprocVecEnv([factory, factory], start_method="fork")
    try:
        observations = vec_env.reset()
        assert observations["state"].shape == (2, 4) and observations["instruction"].shape == (2, 16)
        _, _, _, infos = vec_env.step(np.zeros((2, 8), np.float32))
        assert [info["chunk_steps"] for info in infos] == [4, 4]
    finally:
        vec_env.close()


def test_eval_callback_reads_chunk_success(tmp_path):
    make = lambda: Monitor(ActionChunkWrapper(gym.make(ENV_ID), chunk_size=4))  # noqa: E731
    model = PPO("MlpPolicy", DummyVecEnv([make]), n_steps=32, batch_size=32, n_epochs=1, seed=0, device="cpu")
    callback = EvalCallback(DummyVecEnv([make]), n_eval_episodes=3, eval_freq=32, log_path=str(tmp_path), verbose=0)
    model.learn(64, callback=callback)
    successes = np.load(tmp_path / "evaluations.npz")["successes"]
    assert successes.shape == (2, 3) and set(np.unique(successes)) <= {0.0, 1.0}


# --- instruction observations ----------------------------------------------------------------------


def test_tokenize_is_a_stable_word_hash_with_padding():
    tokens = tokenize_instruction("Reach the goal!", max_tokens=6, vocab_size=4096)
    expected = [zlib.crc32(word.encode()) % 4095 + 1 for word in ("reach", "the", "goal")]
    np.testing.assert_array_equal(tokens, expected + [0, 0, 0])
    assert tokens.dtype == np.int64
    pick_place = tokenize_instruction("pick-place the puck", 4)
    pick_up = tokenize_instruction("PICK up the block", 4)
    assert pick_place[0] == pick_up[0] and pick_place[2] == pick_up[2]  # shared words share ids
    assert tokens.min() >= 0 and tokenize_instruction("a b c d e", 4, vocab_size=3).max() <= 2


def test_tokenize_truncates_long_instructions_and_rejects_bad_input():
    long = tokenize_instruction("one two three four five", max_tokens=3)
    np.testing.assert_array_equal(long, tokenize_instruction("one two three", max_tokens=3))
    with pytest.raises(ValueError, match="str"):
        tokenize_instruction(None)  # type: ignore[arg-type]
    with pytest.raises(ValueError, match="vocab_size"):
        tokenize_instruction("x", vocab_size=1)


def test_instruction_wrapper_space_and_flat_layout():
    env = InstructionWrapper(gym.make(ENV_ID), max_tokens=5)
    observation, _ = env.reset(seed=0)
    assert env.observation_space.contains(observation)
    np.testing.assert_array_equal(observation["instruction"], tokenize_instruction("reach the goal", 5))
    flat = spaces.flatten(env.observation_space, observation)
    assert flat_observation_dim(env.observation_space) == len(flat) == 5 + 4
    np.testing.assert_array_equal(flat[:5], observation["instruction"])
    np.testing.assert_allclose(flat[5:], observation["state"])


def test_instruction_wrapper_needs_an_instruction():
    with pytest.raises(ValueError, match="instruction"):
        InstructionWrapper(CountingEnv())
    env = InstructionWrapper(CountingEnv(), instruction="count up")
    assert env.reset()[0]["instruction"][0] == tokenize_instruction("count up")[0]


def test_instruction_follows_the_env_between_resets():
    env = InstructionWrapper(gym.make(ENV_ID))
    env.unwrapped.instruction = "go somewhere else"  # a multi-task env switching its task
    observation, _ = env.reset(seed=0)
    np.testing.assert_array_equal(observation["instruction"], tokenize_instruction("go somewhere else"))
    fixed = InstructionWrapper(gym.make(ENV_ID), instruction="stay")
    fixed.unwrapped.instruction = "something else"
    np.testing.assert_array_equal(fixed.reset()[0]["instruction"], tokenize_instruction("stay"))


def test_flatten_observations_matches_gymnasium_flatten_per_row():
    space = spaces.Dict({"state": spaces.Box(-1, 1, (3,), np.float32), "task": spaces.Discrete(4, start=1)})
    samples = [space.sample() for _ in range(5)]
    batch = {key: np.stack([np.asarray(sample[key]) for sample in samples]) for key in space.spaces}
    expected = np.stack([spaces.flatten(space, sample) for sample in samples]).astype(np.float32)
    np.testing.assert_allclose(flatten_observations(space, batch), expected)
