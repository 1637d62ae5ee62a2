"""Demonstration datasets: Minari round trip, labels, and clear errors for bad datasets."""

from __future__ import annotations

import importlib.util

import gymnasium as gym
import minari
import numpy as np
import pytest
from gymnasium import spaces

import pfrl_gym  # noqa: F401  (registers the env ids)
from pfrl_gym.data.demos import collect_demos, dataset_summary, default_dataset_id, load_demos
from pfrl_gym.envs import PointReachEnv, PointReachExpert, make_expert

POINT_REACH = "pfrl_gym/PointReach-v0"
DICT_POINT_REACH = "pfrl_gym_test/DictPointReach-v0"
N_EPISODES = 6


class DictPointReachEnv(PointReachEnv):
    """PointReach with a Dict observation, to exercise flattening on load."""

    def __init__(self, **kwargs):
        super().__init__(**kwargs)
        box = spaces.Box(-1.0, 1.0, shape=(2,), dtype=np.float32)
        self.observation_space = spaces.Dict({"position": box, "goal": box})

    def _observation(self) -> dict[str, np.ndarray]:
        return {"position": self._position.copy(), "goal": self._goal.copy()}


class DictPointReachExpert:
    def __init__(self, env: gym.Env):
        self.expert = PointReachExpert(env)

    def reset(self, observation, info) -> None:
        pass

    def act(self, observation) -> np.ndarray:
        return self.expert.act(np.concatenate([observation["position"], observation["goal"]]))


class StandStillExpert:
    def reset(self, observation, info) -> None:
        pass

    def act(self, observation) -> np.ndarray:
        return np.zeros(2, dtype=np.float32)


if DICT_POINT_REACH not in gym.registry:
    gym.register(id=DICT_POINT_REACH, entry_point=DictPointReachEnv, max_episode_steps=50)


def rerun_episode(episode_seed: int, noise: float) -> tuple[np.ndarray, np.ndarray, bool]:
    """The episode that collect_demos should have stored for this seed, replayed independently."""
    env = gym.make(POINT_REACH)
    expert = make_expert(env, noise=noise, seed=episode_seed)
    observation, info = env.reset(seed=episode_seed)
    expert.reset(observation, info)
    observations, actions, success, done = [observation], [], False, False
    while not done:
        action = expert.act(observation)
        observation, _, terminated, truncated, info = env.step(action)
        observations.append(observation)
        actions.append(action)
        success = success or info["is_success"]
        done = terminated or truncated
    return np.asarray(observations), np.asarray(actions), success


@pytest.fixture(scope="module")
def noisy_dataset(tmp_path_factory):
    return collect_demos(POINT_REACH, N_EPISODES, noise=0.3, seed=10, path=tmp_path_factory.mktemp("d") / "noisy")


def test_round_trip_matches_a_replay_of_the_same_seeds(noisy_dataset):
    trajectories = load_demos(noisy_dataset)
    assert len(trajectories) == N_EPISODES
    for i, trajectory in enumerate(trajectories):
        observations, actions, success = rerun_episode(10 + i, noise=0.3)
        assert trajectory.observations.dtype == np.float32 and trajectory.observations.shape[1] == 4
        np.testing.assert_array_equal(trajectory.observations, observations)
        np.testing.assert_array_equal(trajectory.actions, actions)
        assert trajectory.success == success
        assert trajectory.task == "point-reach"
        assert trajectory.instruction == "reach the goal"
        assert trajectory.info == {"seed": 10 + i, "source": "expert", "noise": 0.3}


def test_dataset_is_readable_by_minari_with_per_step_success(noisy_dataset):
    dataset = minari.MinariDataset(noisy_dataset / "data")
    assert dataset.total_episodes == N_EPISODES
    assert dataset.spec.env_spec.id == POINT_REACH
    episode = next(dataset.iterate_episodes([2]))
    is_success = episode.infos["is_success"]
    assert is_success.dtype == bool and len(is_success) == len(episode.observations)
    assert is_success[-1] == load_demos(noisy_dataset)[2].success
    assert dataset.storage.metadata["pfrl_gym"]["expert"] == "PointReachExpert"


def test_summary_counts_successes(noisy_dataset):
    trajectories = load_demos(noisy_dataset)
    summary = dataset_summary(noisy_dataset)
    assert summary["episodes"] == N_EPISODES
    assert summary["steps"] == sum(trajectory.num_steps for trajectory in trajectories)
    assert summary["successes"] == sum(trajectory.success for trajectory in trajectories)
    assert summary["env_id"] == POINT_REACH and summary["tasks"] == ["point-reach"]
    assert summary["noise"] == 0.3 and summary["dataset_id"] == default_dataset_id(POINT_REACH, 0.3)


def test_noise_controls_success(tmp_path):
    clean = dataset_summary(collect_demos(POINT_REACH, N_EPISODES, noise=0.0, path=tmp_path / "clean"))
    noisy = dataset_summary(collect_demos(POINT_REACH, N_EPISODES, noise=2.0, path=tmp_path / "noisy"))
    assert clean["success_rate"] == 1.0
    assert noisy["successes"] < N_EPISODES
    assert noisy["steps"] > clean["steps"]


def test_given_expert_is_used_and_named(tmp_path):
    path = collect_demos(POINT_REACH, 2, expert=StandStillExpert(), path=tmp_path / "still")
    trajectories = load_demos(path)
    assert not any(trajectory.success for trajectory in trajectories)
    assert all(np.all(trajectory.actions == 0) for trajectory in trajectories)
    assert all(trajectory.num_steps == 50 for trajectory in trajectories)
    assert dataset_summary(path)["expert"] == "StandStillExpert"


def test_max_episode_steps_and_env_kwargs_are_applied(tmp_path):
    path = collect_demos(POINT_REACH, 2, path=tmp_path / "short", max_episode_steps=3, env_kwargs={"step_size": 0.01})
    for trajectory in load_demos(path):
        assert trajectory.num_steps == 3 and not trajectory.success
        np.testing.assert_allclose(np.abs(np.diff(trajectory.observations[:, :2], axis=0)).max(), 0.01, atol=1e-6)


def test_dict_observations_are_flattened(tmp_path):
    env = gym.make(DICT_POINT_REACH)
    with pytest.warns(UserWarning, match="cannot be stored"):  # the test env's entry point is a class
        path = collect_demos(DICT_POINT_REACH, 2, expert=DictPointReachExpert(env), path=tmp_path / "dict")
    trajectory = load_demos(path, observation_space=env.observation_space)[0]
    observation, _ = env.reset(seed=0)
    assert trajectory.observations.shape[1] == 4 and trajectory.success
    np.testing.assert_array_equal(trajectory.observations[0], spaces.flatten(env.observation_space, observation))


def test_minari_root_and_dataset_id(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "root"))
    path = collect_demos(POINT_REACH, 2, dataset_id="pfrl_gym_test/reach/expert-v0")
    assert path == tmp_path / "root" / "pfrl_gym_test" / "reach" / "expert-v0"
    assert len(load_demos("pfrl_gym_test/reach/expert-v0")) == 2
    assert minari.load_dataset("pfrl_gym_test/reach/expert-v0").total_episodes == 2
    assert "pfrl_gym_test/reach/expert-v0" in minari.list_local_datasets()


def test_a_relative_path_is_written_where_it_says(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    directory = collect_demos("pfrl_gym/PointReach-v0", 2, path="runs/demos")
    assert directory == tmp_path / "runs" / "demos"
    assert (tmp_path / "runs" / "demos" / "data").is_dir()
    assert dataset_summary("runs/demos")["episodes"] == 2


def test_missing_dataset_raises_file_not_found(tmp_path, monkeypatch):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path / "root"))
    with pytest.raises(FileNotFoundError, match=r"nowhere.*collect"):
        load_demos(tmp_path / "nowhere")
    with pytest.raises(FileNotFoundError, match=r"pfrl_gym_test/absent-v0.*MINARI_DATASETS_PATH"):
        dataset_summary("pfrl_gym_test/absent-v0")


def test_directory_that_is_not_a_dataset_is_refused(tmp_path):
    (tmp_path / "other").mkdir()
    (tmp_path / "other" / "notes.txt").write_text("mine")
    with pytest.raises(ValueError, match="not a Minari dataset"):
        load_demos(tmp_path / "other")
    with pytest.raises(FileExistsError, match="not a Minari dataset"):
        collect_demos(POINT_REACH, 1, path=tmp_path / "other", overwrite=True)
    assert (tmp_path / "other" / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize(
    "damage",
    [
        pytest.param(lambda data: (data / "main_data.hdf5").write_bytes(b"\x00garbage" * 64), id="garbled-hdf5"),
        pytest.param(
            lambda data: (data / "main_data.hdf5").write_bytes((data / "main_data.hdf5").read_bytes()[:3000]),
            id="truncated-hdf5",
        ),
        pytest.param(lambda data: (data / "metadata.json").write_text('{"total_episodes": 6, "da'), id="garbled-json"),
        pytest.param(lambda data: (data / "main_data.hdf5").unlink(), id="missing-hdf5"),
    ],
)
def test_corrupt_dataset_raises_value_error(tmp_path, damage):
    path = collect_demos(POINT_REACH, 3, path=tmp_path / "demos")
    damage(path / "data")
    with pytest.raises(ValueError, match=r"corrupt or unreadable.*re-collect it with `pfrl-zoo collect"):
        load_demos(path)
    with pytest.raises(ValueError, match=str(path / "data")):
        dataset_summary(path)


def test_space_mismatch_raises(noisy_dataset):
    env = gym.make(POINT_REACH)
    assert len(load_demos(noisy_dataset, observation_space=env.observation_space, action_space=env.action_space)) == 6
    with pytest.raises(ValueError, match=r"observation space .*PointReach-v0"):
        load_demos(noisy_dataset, observation_space=spaces.Box(-1.0, 1.0, shape=(5,), dtype=np.float32))
    with pytest.raises(ValueError, match="action space"):
        load_demos(noisy_dataset, action_space=spaces.Box(-2.0, 2.0, shape=(2,), dtype=np.float32))


def test_existing_dataset_is_kept_unless_overwrite(tmp_path):
    path = collect_demos(POINT_REACH, 2, seed=0, path=tmp_path / "demos")
    before = load_demos(path)
    with pytest.raises(FileExistsError, match="overwrite=True"):
        collect_demos(POINT_REACH, 4, seed=100, path=path)
    after_refusal = load_demos(path)
    assert len(after_refusal) == 2
    np.testing.assert_array_equal(after_refusal[1].observations, before[1].observations)

    collect_demos(POINT_REACH, 4, seed=100, path=path, overwrite=True)
    replaced = load_demos(path)
    assert [trajectory.info["seed"] for trajectory in replaced] == [100, 101, 102, 103]
    assert sorted(p.name for p in tmp_path.iterdir()) == ["demos"]  # no staging or backup left behind


@pytest.mark.parametrize(
    "kwargs, match",
    [({"n_episodes": 0}, "n_episodes"), ({"noise": -0.1}, "noise"), ({"dataset_id": "bad id!"}, "Minari id")],
)
def test_bad_arguments_raise(tmp_path, monkeypatch, kwargs, match):
    monkeypatch.setenv("MINARI_DATASETS_PATH", str(tmp_path))
    arguments = {"n_episodes": 1, **kwargs}
    with pytest.raises(ValueError, match=match):
        collect_demos(POINT_REACH, **arguments)


@pytest.mark.skipif(importlib.util.find_spec("pfrl_gym.envs.metaworld") is None, reason="Meta-World adapter absent")
def test_metaworld_reach_demos(tmp_path):
    from pfrl_gym.envs.metaworld import register_metaworld_envs

    register_metaworld_envs()
    path = collect_demos("pfrl_gym/MetaWorld-reach-v3", 2, path=tmp_path / "reach")
    trajectories = load_demos(path)
    env = gym.make("pfrl_gym/MetaWorld-reach-v3")
    assert len(trajectories) == 2
    for trajectory in trajectories:
        assert trajectory.observations.shape[1] == spaces.flatdim(env.observation_space)
        assert trajectory.actions.shape[1] == spaces.flatdim(env.action_space)
        assert trajectory.success and trajectory.instruction
        assert trajectory.task == env.unwrapped.task_name


@pytest.mark.skipif(importlib.util.find_spec("pfrl_gym.envs.metaworld") is None, reason="Meta-World adapter absent")
def test_demos_continue_the_given_steps_past_the_first_success(tmp_path):
    from pfrl_gym.envs.metaworld import register_metaworld_envs

    register_metaworld_envs()
    reach = "pfrl_gym/MetaWorld-reach-v3"
    ended = load_demos(collect_demos(reach, 2, seed=7, path=tmp_path / "ended"))
    held = load_demos(collect_demos(reach, 2, seed=7, path=tmp_path / "held", steps_after_success=12))
    for short, long in zip(ended, held, strict=True):
        assert short.success and long.success
        assert len(long.actions) == len(short.actions) + 12  # the same expert, 12 more steps at the goal
        np.testing.assert_array_equal(long.actions[: len(short.actions)], short.actions)
    summary = dataset_summary(tmp_path / "held")
    assert summary["success_rate"] == 1.0


def test_steps_after_success_needs_an_env_that_runs_past_success(tmp_path):
    with pytest.raises(ValueError, match="terminate_on_success=False"):
        collect_demos(POINT_REACH, 1, path=tmp_path / "d", steps_after_success=5)
    with pytest.raises(ValueError, match="steps_after_success"):
        collect_demos(POINT_REACH, 1, path=tmp_path / "d", steps_after_success=-1)
    assert not (tmp_path / "d").exists()
