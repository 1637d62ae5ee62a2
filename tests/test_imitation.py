"""The SFT stage (issue #15): data normalisation, per-episode batches, std calibration, chunk execution."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
import torch as th

import pfrl_gym  # noqa: F401  (registers env ids)
from pfrl_gym.algos.pf_awr import PFAWR
from pfrl_gym.algos.policies import STATE_STD_FLOOR
from pfrl_gym.data import Trajectory
from pfrl_gym.data.buffer import TrajectoryBuffer
from pfrl_gym.wrappers import ActionChunkWrapper

POINT_REACH = "pfrl_gym/PointReach-v0"
CHUNK = 5


def chunked_env(**kwargs) -> gym.Env:
    """PointReach in chunks with state observations (the conftest demos carry no instruction)."""
    return ActionChunkWrapper(gym.make(POINT_REACH), CHUNK, **kwargs)


def bc(demos, steps: int = 0, **kwargs) -> PFAWR:
    kwargs = {"beta": None, "batch_size": 64, "policy_kwargs": {"trunk": "mlp", "mlp_hidden": (64, 64)}, **kwargs}
    kwargs.setdefault("field_kwargs", {"hidden_dim": 32})
    kwargs.setdefault("final_field_updates", 0)
    model = PFAWR("ChunkedPolicy", chunked_env(), demos, seed=0, **kwargs)
    return model.learn(steps) if steps else model


# --- normalisation -------------------------------------------------------------------------------------


def test_state_statistics_are_the_datasets_and_survive_save_load(point_reach_demos, tmp_path):
    model = bc(point_reach_demos)
    states = np.concatenate([t.observations[:-1] for t in point_reach_demos])
    policy = model.policy
    np.testing.assert_allclose(policy.state_loc.numpy(), states.mean(axis=0), atol=2e-2)
    np.testing.assert_allclose(policy.state_scale.numpy(), np.maximum(states.std(axis=0), STATE_STD_FLOOR), rtol=5e-2)
    assert not th.allclose(policy.head.action_scale, th.ones_like(policy.head.action_scale))
    model.learn(30)
    model.save(tmp_path / "bc.zip")
    loaded = PFAWR.load(tmp_path / "bc.zip")
    for name in ("state_loc", "state_scale"):
        assert th.equal(getattr(loaded.policy, name), getattr(policy, name))
    assert th.equal(loaded.policy.head.action_loc, policy.head.action_loc)
    assert th.equal(loaded.policy.head.log_std, policy.head.log_std)


def test_a_reloaded_policy_gives_the_same_actions(point_reach_demos, tmp_path):
    model = bc(point_reach_demos, steps=50)
    model.save(tmp_path / "bc.zip")
    loaded = PFAWR.load(tmp_path / "bc.zip")
    env = chunked_env()
    observation, _ = env.reset(seed=3)
    for deterministic in (True, False):
        th.manual_seed(1)
        first, _ = model.predict(observation, deterministic=deterministic)
        th.manual_seed(1)
        second, _ = loaded.predict(observation, deterministic=deterministic)
        np.testing.assert_array_equal(first, second)


def test_normalisation_makes_imitation_invariant_to_the_state_scale(point_reach_demos):
    """A dataset whose states are scaled by 1000 trains the same (normalised) inputs."""
    scaled = [Trajectory(t.observations * 1000.0, t.success, t.task, t.actions) for t in point_reach_demos]
    plain, big = bc(point_reach_demos), bc(scaled)
    state = th.as_tensor(point_reach_demos[0].observations[:8])
    normalised = [
        (observation - model.policy.state_loc) / model.policy.state_scale
        for observation, model in ((state, plain), (state * 1000.0, big))
    ]
    th.testing.assert_close(normalised[0], normalised[1], rtol=1e-3, atol=1e-3)


def test_non_finite_training_states_are_refused(point_reach_demos):
    model = bc(point_reach_demos)
    flat = np.zeros((4, model.policy.layout.flat_dim), dtype=np.float32)
    flat[1, -1] = np.nan
    with pytest.raises(ValueError, match="NaN"):
        model.policy.fit_data_statistics(flat)


# --- batches -------------------------------------------------------------------------------------------


def test_trajectory_sampling_counts_each_episode_once():
    buffer = TrajectoryBuffer(feature_dim=1)
    buffer.add(Trajectory(np.zeros((101, 1), np.float32), False, "t"))  # 100 transitions
    buffer.add(Trajectory(np.ones((11, 1), np.float32), True, "t"))  # 10 transitions
    rng = np.random.default_rng(0)
    per_step = buffer.sample(20_000, rng, per="transition").success.mean()
    per_episode = buffer.sample(20_000, rng, per="trajectory").success.mean()
    assert per_step == pytest.approx(10 / 110, abs=0.01)
    assert per_episode == pytest.approx(0.5, abs=0.02)
    successes = buffer.sample(500, rng, per="trajectory", successes_only=True)
    assert successes.success.all() and (buffer.observations[successes.t] == 1).all()
    with pytest.raises(ValueError, match="per must be"):
        buffer.sample(4, rng, per="episode")


def test_success_only_bc_never_imitates_a_failure(point_reach_demos):
    model = bc(point_reach_demos, imitate_failures=False)
    batch = model.sample_imitation_batch(512)
    assert batch.success.all()
    assert bc(point_reach_demos).sample_imitation_batch(512).success.mean() < 1.0


def test_bc_trains_no_field_inside_its_steps_and_the_field_after(point_reach_demos):
    model = bc(point_reach_demos, steps=20, final_field_updates=7)
    assert model.progress_field.num_updates == 7
    pf_awr = bc(point_reach_demos, beta=0.5, steps=20)
    assert pf_awr.progress_field.num_updates == 20


# --- the std -------------------------------------------------------------------------------------------


def test_calibrated_std_is_the_spread_of_the_data_around_the_mean(point_reach_demos):
    model = bc(point_reach_demos, steps=40, calibrate_std=False)
    observations, chunks = model.imitated_data()
    before = model.policy.action_std().clone()
    model.policy.calibrate_std(observations, chunks)
    with th.no_grad():
        mean = model.policy.head.distribution(model.policy.features(observations)).mean
    rms = (th.as_tensor(chunks) - mean).pow(2).mean(dim=0).sqrt()
    th.testing.assert_close(model.policy.action_std(), rms, rtol=1e-4, atol=1e-5)
    assert not th.allclose(before, model.policy.action_std())


# --- chunk execution -----------------------------------------------------------------------------------


class Counter(gym.Env):
    """Observation = steps taken; action 1-d; records every executed action."""

    observation_space = gym.spaces.Box(0, 1000, (1,), np.float32)
    action_space = gym.spaces.Box(-100, 100, (1,), np.float32)

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.t, self.executed = 0, []
        return np.array([0.0], np.float32), {}

    def step(self, action):
        self.t += 1
        self.executed.append(float(action[0]))
        return np.array([self.t], np.float32), 0.0, False, self.t >= 20, {"is_success": False}


@pytest.mark.parametrize("execute_steps", [1, 2, 5])
def test_receding_horizon_runs_the_first_k_actions(execute_steps):
    env = ActionChunkWrapper(Counter(), 5, execute_steps=execute_steps)
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.arange(5, dtype=np.float32))
    assert info["chunk_steps"] == execute_steps
    assert env.unwrapped.executed == list(range(execute_steps))
    steps, truncated = 1, False
    while not truncated:
        truncated = env.step(np.zeros(5, np.float32))[3]
        steps += 1
    assert steps == -(-20 // execute_steps)  # queries to reach the 20-step horizon


def test_temporal_ensembling_averages_the_overlapping_predictions():
    m = 0.5
    env = ActionChunkWrapper(Counter(), 3, temporal_ensemble=m)
    env.reset(seed=0)
    chunks = [
        np.array([10, 11, 12], np.float32),
        np.array([20, 21, 22], np.float32),
        np.array([30, 31, 32], np.float32),
    ]
    for chunk in chunks:
        assert env.step(chunk)[4]["chunk_steps"] == 1
    w = np.exp(-m * np.arange(3))  # oldest chunk first
    expected = [10.0, (w[0] * 11 + w[1] * 20) / w[:2].sum(), (w[0] * 12 + w[1] * 21 + w[2] * 30) / w.sum()]
    np.testing.assert_allclose(env.unwrapped.executed, expected, rtol=1e-5)
    env.reset(seed=1)  # a new episode forgets the old chunks
    env.step(chunks[2])
    assert env.unwrapped.executed == [30.0]


def test_bad_execution_options_raise():
    with pytest.raises(ValueError, match="execute_steps"):
        ActionChunkWrapper(Counter(), 3, execute_steps=4)
    with pytest.raises(ValueError, match="temporal_ensemble"):
        ActionChunkWrapper(Counter(), 3, execute_steps=2, temporal_ensemble=0.1)
    with pytest.raises(ValueError, match="m"):
        ActionChunkWrapper(Counter(), 3, temporal_ensemble=-1.0)


def test_validation_episodes_are_held_out_and_scored(point_reach_demos):
    successes = sum(t.success for t in point_reach_demos)
    model = bc(point_reach_demos, validation_episodes=3, imitate_failures=False)
    assert sum(ok for _, ok, _ in model.progress_field.buffer.trajectories()) == successes - 3
    before = model.validation_metrics()
    model.learn(60)
    after = model.validation_metrics()
    assert set(after) == {"validation/imitation_loss", "validation/action_mse"}
    assert after["validation/action_mse"] < before["validation/action_mse"]
    with pytest.raises(ValueError, match="validation_episodes"):
        bc(point_reach_demos[:2], validation_episodes=2)


def test_an_untrained_bc_field_is_warmed_up_by_the_online_algorithm_that_reads_it(point_reach_demos, tmp_path):
    from pfrl_gym.algos.groups import make_group_vec_env
    from pfrl_gym.algos.pf_grpo import PFGRPO

    def groups():
        return make_group_vec_env(POINT_REACH, 1, 2, chunk_size=CHUNK, seed=0, instruction=False)

    model = bc(point_reach_demos, steps=10)
    assert model.progress_field.num_updates == 0  # BC never trains the field it does not read
    model.save(tmp_path / "bc.zip")
    online = PFGRPO.from_pretrained(
        tmp_path / "bc.zip", groups(), field_warmup_updates=9, pf_updates_per_iteration=2, pf_batch_size=32,
        batch_size=32, n_epochs=1, seed=0,
    )  # fmt: skip
    online.learn(1, log_interval=0)  # one iteration
    assert online.progress_field.num_updates == 9 + 2
    grpo = PFGRPO.from_pretrained(
        tmp_path / "bc.zip", groups(), lambda_prog=0.0, seed=0, field_warmup_updates=9, batch_size=32, n_epochs=1,
    )  # fmt: skip
    grpo.learn(1, log_interval=0)
    assert grpo.progress_field.num_updates == 0  # plain GRPO does no field work


def test_execution_options_reach_the_offline_evaluation_env_and_are_refused_online():
    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.config import resolve_config
    from pfrl_gym.zoo.errors import ZooError
    from pfrl_gym.zoo.train import env_setup

    spec = get_algo("bc")
    config = resolve_config(spec, POINT_REACH, overrides={"execute_steps": 2})
    env = env_setup(spec, POINT_REACH, config).make()
    assert env.execute_steps == 2 and env.temporal_ensemble is None
    config = resolve_config(spec, POINT_REACH, overrides={"temporal_ensemble": 0.01})
    assert env_setup(spec, POINT_REACH, config).make().temporal_ensemble == 0.01
    with pytest.raises(ZooError, match="does not apply"):
        resolve_config(get_algo("pf_grpo"), POINT_REACH, overrides={"execute_steps": 2})
    with pytest.raises(ZooError, match="execute_steps"):
        env_setup(spec, POINT_REACH, resolve_config(spec, POINT_REACH, overrides={"execute_steps": 9})).make()
