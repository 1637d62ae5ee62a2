"""PF-AWR (offline PF-RL, eq. offline_awbc): it beats BC on half-noisy PointReach, persists, logs, validates data."""

from __future__ import annotations

import dataclasses

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import Recorder
from stable_baselines3.common.logger import Logger

from pfrl_gym.algos.common import RawFeatures
from pfrl_gym.algos.groups import make_group_vec_env
from pfrl_gym.algos.pf_awr import PFAWR
from pfrl_gym.data import Trajectory
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
from pfrl_gym.wrappers.instruction import InstructionWrapper, tokenize_instruction

POINT_REACH = "pfrl_gym/PointReach-v0"
H = 2
SMALL = dict(batch_size=32, policy_kwargs=dict(trunk="mlp", mlp_hidden=(64, 64)), field_kwargs=dict(hidden_dim=32))


def state_env() -> gym.Env:
    """PointReach with chunks of ``H`` and plain state observations (the demos carry no instruction)."""
    return ActionChunkWrapper(gym.make(POINT_REACH), H)


def deterministic_success(model: PFAWR, n_episodes: int = 100, seed: int = 10_000) -> float:
    """Deterministic success over ``n_episodes`` held-out reset seeds ``seed, seed + 1, ...``, batched."""
    envs = make_group_vec_env(POINT_REACH, n_episodes, 1, chunk_size=H, seed=seed, instruction=False)

    def act(observations):
        with torch.no_grad():
            actions, log_probs, _ = model.policy.forward(observations, deterministic=True)
        return actions.numpy(), log_probs.numpy(), None

    return envs.collect_episodes(act, iteration=0, terminal_features=False)[1].success_rate


def with_instruction(trajectories: list[Trajectory]) -> list[Trajectory]:
    return [dataclasses.replace(t, instruction="reach the goal") for t in trajectories]


def test_pf_awr_beats_bc_on_half_noisy_demos(point_reach_demos):
    """Same 60 demos (odd seeds with action noise 3.0), same steps and schedule: PF-AWR > BC (deterministic)."""
    assert 0.3 < np.mean([t.success for t in point_reach_demos]) < 0.9  # the data really is mixed
    common = dict(
        batch_size=64,
        learning_rate=lambda remaining: 1e-3 * remaining,
        policy_kwargs=dict(trunk="mlp"),
        field_kwargs=dict(hidden_dim=128),
    )
    results = {}
    for seed in (0, 1):
        # BC trains no field (pf_updates_per_step=0): it does not change BC's objective, only its cost
        bc = PFAWR(
            "ChunkedPolicy", state_env(), point_reach_demos, beta=None, pf_updates_per_step=0, seed=seed, **common
        )
        # the failures here are near-random actions (noise 3.0): PF-AWR leaves them out
        awr = PFAWR(
            "ChunkedPolicy", state_env(), point_reach_demos, beta=0.5, imitate_failures=False, seed=seed, **common
        )
        results[seed] = [deterministic_success(model.learn(600, log_interval=0)) for model in (bc, awr)]
    # measured: seed 0 BC 0.39 / PF-AWR 0.59, seed 1 BC 0.34 / PF-AWR 0.71 (5 seeds: 0.43 vs 0.69 mean)
    for bc_success, awr_success in results.values():
        assert awr_success > bc_success + 0.05, results
    assert np.mean([awr - bc for bc, awr in results.values()]) > 0.15, results


def test_failed_demonstrations_are_imitated_unless_left_out(point_reach_demos):
    demos = point_reach_demos[:12]
    assert any(not t.success for t in demos) and any(t.success for t in demos)
    rng = np.random.default_rng(0)
    scrambled = [
        t if t.success else dataclasses.replace(t, actions=rng.uniform(-1, 1, t.actions.shape).astype(np.float32))
        for t in demos
    ]

    def trained(data, **kwargs):
        model = PFAWR("ChunkedPolicy", state_env(), data, beta=0.5, seed=3, **SMALL, **kwargs)
        return torch.cat([p.detach().flatten() for p in model.learn(15, log_interval=0).policy.parameters()])

    # left out, failed actions never enter the loss: scrambling them changes nothing, bit for bit
    assert torch.equal(trained(demos, imitate_failures=False), trained(scrambled, imitate_failures=False))
    assert not torch.equal(trained(demos), trained(scrambled))  # the default imitates them


def test_save_load_keeps_policy_and_field(point_reach_demos, tmp_path):
    env = ActionChunkWrapper(InstructionWrapper(gym.make(POINT_REACH)), H)
    demos = with_instruction(point_reach_demos[:10])
    model = PFAWR("ChunkedPolicy", env, demos, beta=0.5, seed=1, **SMALL).learn(20, log_interval=0)
    model.save(tmp_path / "awr.zip")
    loaded = PFAWR.load(tmp_path / "awr.zip", device="cpu")

    assert loaded.num_timesteps == 20 and loaded.chunk_size == H and loaded.beta == 0.5
    observation = env.observation_space.sample()
    np.testing.assert_array_equal(
        model.predict(observation, deterministic=True)[0], loaded.predict(observation, deterministic=True)[0]
    )
    stored = [Trajectory(o, ok, task) for o, ok, task in model.progress_field.buffer.trajectories()]
    assert len(stored) == 10
    before = model.progress_field.advantages(stored, model.encoder)
    after = loaded.progress_field.advantages(stored, loaded.encoder)
    for x, y in zip(before, after, strict=True):
        np.testing.assert_array_equal(x, y)
    assert loaded.progress_field.num_updates == model.progress_field.num_updates == 20
    np.testing.assert_array_equal(
        loaded.progress_field.buffer.actions[: loaded.progress_field.buffer.num_steps],
        model.progress_field.buffer.actions[: model.progress_field.buffer.num_steps],
    )
    loaded.learn(5, log_interval=0, reset_num_timesteps=False)
    assert loaded.num_timesteps == 25


def test_learn_logs_progress_and_weights(point_reach_demos):
    model = PFAWR(
        "ChunkedPolicy",
        state_env(),
        point_reach_demos[:10],
        beta=0.5,
        imitate_failures=False,
        diagnostics_interval=10,
        seed=0,
        **SMALL,
    )
    recorder = Recorder()
    model.set_logger(Logger(None, [recorder]))
    model.learn(20, log_interval=10)
    assert len(recorder.rows) == 2
    row = recorder.rows[-1]
    for key in (
        "progress/td_loss",
        "progress/step_loss",
        "progress/advantage_mean",
        "progress/voc_success",
        "train/weight_mean",
        "train/weight_max",
        "train/weight_clipped_fraction",
        "train/imitated_fraction",
        "train/imitation_loss",
    ):
        assert key in row and np.isfinite(row[key]), key
    # the failed demonstrations are left out: imitation batches are drawn from the successes
    assert row["train/imitated_fraction"] == 1.0


def test_bc_logs_no_weights(point_reach_demos):
    model = PFAWR(
        "ChunkedPolicy", state_env(), point_reach_demos[:4], beta=None, final_field_updates=3, seed=0, **SMALL
    )
    recorder = Recorder()
    model.set_logger(Logger(None, [recorder]))
    model.learn(5, log_interval=5)
    assert "progress/td_loss" in recorder.rows[0]  # from the field updates after the last step
    assert model.progress_field.num_updates == 3
    assert not any(key.startswith("train/weight") for key in recorder.rows[0])


def test_minari_dataset_path(tmp_path):
    from pfrl_gym.data import collect_demos

    path = collect_demos(POINT_REACH, n_episodes=3, noise=0.5, path=tmp_path / "reach")
    env = ActionChunkWrapper(InstructionWrapper(gym.make(POINT_REACH)), H)
    model = PFAWR("ChunkedPolicy", env, path, beta=0.5, seed=0, **SMALL)
    assert len(model.progress_field.buffer) == 3 and model.chunk_size == H
    model.learn(3, log_interval=0)


def test_dataset_without_actions_raises(point_reach_demos):
    demos = [dataclasses.replace(t, actions=None) for t in point_reach_demos[:3]]
    with pytest.raises(ValueError, match="without actions"):
        PFAWR("ChunkedPolicy", state_env(), demos, **SMALL)


def test_dataset_from_another_env_raises(point_reach_demos):
    wrong_observations = [
        Trajectory(t.observations[:, :3], t.success, t.task, t.actions) for t in point_reach_demos[:3]
    ]
    with pytest.raises(ValueError, match="different env"):
        PFAWR("ChunkedPolicy", state_env(), wrong_observations, **SMALL)
    # 4-d actions cannot tile the 6 values of a 3-step chunk of 2-d PointReach actions
    wrong_actions = [
        Trajectory(t.observations, t.success, t.task, np.tile(t.actions, 2)) for t in point_reach_demos[:3]
    ]
    with pytest.raises(ValueError, match="ActionChunkWrapper"):
        PFAWR("ChunkedPolicy", ActionChunkWrapper(gym.make(POINT_REACH), 3), wrong_actions, **SMALL)


def test_missing_dataset_and_bad_beta_raise():
    with pytest.raises(ValueError, match="needs a dataset"):
        PFAWR("ChunkedPolicy", state_env(), None)
    with pytest.raises(ValueError, match="beta"):
        PFAWR("ChunkedPolicy", state_env(), [], beta=0.0)


def test_raw_features_scale_word_ids(point_reach_demos):
    env = ActionChunkWrapper(InstructionWrapper(gym.make(POINT_REACH)), H)
    model = PFAWR("ChunkedPolicy", env, with_instruction(point_reach_demos[:4]), features="raw", seed=0, **SMALL)
    flat = model.progress_field.buffer.observations[:5]
    features = model.encoder(torch.as_tensor(flat)).numpy()
    tokens = tokenize_instruction("reach the goal")
    np.testing.assert_allclose(features[:, : len(tokens)], np.tile(tokens / 4096.0, (5, 1)), rtol=1e-6)
    np.testing.assert_array_equal(features[:, len(tokens) :], flat[:, len(tokens) :])  # the state as it is
    assert features.max() <= 1.0 and model.progress_field.feature_dim == flat.shape[1]
    assert isinstance(model.encoder, RawFeatures)
    model.learn(3, log_interval=0)
