"""GRPO groups: shared starts within a group, masked full episodes, per-env episode records."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest
from gymnasium import spaces

import pfrl_gym  # noqa: F401  (registers env ids)
from pfrl_gym.algos.groups import GroupRolloutEnv, RolloutStats, make_group_vec_env
from pfrl_gym.envs.point_reach import PointReachEnv
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper
from pfrl_gym.wrappers.instruction import tokenize_instruction

POINT_REACH = "pfrl_gym/PointReach-v0"
COUNTDOWN = "pfrl_gym_test/Countdown-v0"
UNSEEDED = "pfrl_gym_test/UnseededPointReach-v0"
FAR_REACH = "pfrl_gym_test/FarPointReach-v0"


class CountdownEnv(gym.Env):
    """Episode of ``2 + seed % 5`` steps; it succeeds iff the last action's first value is positive.

    Observation ``[steps left, seed]``; ``step_calls`` counts every ``step`` since construction.
    """

    instruction = "count down"
    task_name = "countdown"

    def __init__(self, success_key: str = "is_success"):
        self.success_key = success_key
        self.observation_space = spaces.Box(-np.inf, np.inf, (2,), np.float32)
        self.action_space = spaces.Box(-1.0, 1.0, (1,), np.float32)
        self.step_calls = 0
        self._left, self._seed = 0, 0

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self._seed = 0 if seed is None else seed
        self._left = 2 + self._seed % 5
        return np.array([self._left, self._seed], np.float32), {}

    def step(self, action):
        self.step_calls += 1
        self._left -= 1
        done = self._left == 0
        success = bool(done and action[0] > 0)
        return np.array([self._left, self._seed], np.float32), 1.0, done, False, {self.success_key: success}


class UnseededPointReachEnv(PointReachEnv):
    """A PointReach whose reset ignores the seed: its start comes from a private unseeded RNG."""

    def __init__(self):
        super().__init__()
        self._own_rng = np.random.default_rng()

    def reset(self, *, seed=None, options=None):
        observation, info = super().reset(seed=seed)
        self._position = self._own_rng.uniform(-0.9, 0.9, size=2).astype(np.float32)
        return self._observation(), info


class FarPointReachEnv(PointReachEnv):
    instruction = "reach the far corner"
    task_name = "far-point-reach"


for _env_id, _entry_point in (
    (COUNTDOWN, CountdownEnv),
    (UNSEEDED, UnseededPointReachEnv),
    (FAR_REACH, FarPointReachEnv),
):
    if _env_id not in gym.registry:
        gym.register(id=_env_id, entry_point=_entry_point, max_episode_steps=20)


def random_policy(action_dim: int, seed: int = 0, feature_dim: int = 3):
    """Uniform chunks; log-prob = sum of the chunk (so it can be checked); features from the state."""
    rng = np.random.default_rng(seed)

    def policy_fn(obs):
        state = obs["state"] if isinstance(obs, dict) else obs
        actions = rng.uniform(-1.0, 1.0, (len(state), action_dim)).astype(np.float32)
        features = np.repeat(state[:, :1], feature_dim, axis=1)
        return actions, actions.sum(axis=1), features

    return policy_fn


def group_rows(batch: np.ndarray, venv: GroupRolloutEnv) -> np.ndarray:
    return batch.reshape(venv.n_groups, venv.group_size, -1)


def test_group_members_start_identical_and_stay_identical_under_identical_actions():
    venv = make_group_vec_env(POINT_REACH, n_groups=3, group_size=4, chunk_size=2, seed=5)
    state = group_rows(venv.reset(0)["state"], venv)
    assert (state == state[:, :1]).all()
    assert len({row.tobytes() for row in state[:, 0]}) == 3  # different groups, different starts
    rng = np.random.default_rng(0)
    for _ in range(5):
        group_actions = rng.uniform(-1, 1, (venv.n_groups, venv.action_dim)).astype(np.float32)
        obs, _, _, _ = venv.step(np.repeat(group_actions, venv.group_size, axis=0))
        state = group_rows(obs["state"], venv)
        assert (state == state[:, :1]).all()
    assert len({row.tobytes() for row in state[:, 0]}) == 3


def test_same_iteration_reproduces_starts_and_iterations_differ():
    venv = make_group_vec_env(POINT_REACH, n_groups=3, group_size=2, seed=5)
    first = venv.reset(4)["state"]
    other = venv.reset(5)["state"]
    assert not np.isin(other[:, 0], first[:, 0]).any()
    np.testing.assert_array_equal(venv.reset(4)["state"], first)
    np.testing.assert_array_equal(venv.iteration_seeds(4), 5 + 4 * 3 + np.arange(3))
    with pytest.raises(ValueError, match="iteration"):
        venv.reset(-1)


def test_seeds_count_per_env_id_in_multi_task_runs():
    venv = make_group_vec_env([POINT_REACH, FAR_REACH], n_groups=4, group_size=1, seed=10)
    assert venv.env_ids == [POINT_REACH, FAR_REACH, POINT_REACH, FAR_REACH]
    # each task runs 2 groups per iteration: iteration 3 gives that task seeds 10 + 3 * 2 + (0, 1)
    np.testing.assert_array_equal(venv.iteration_seeds(3), [16, 16, 17, 17])


def test_env_that_ignores_the_seed_raises_a_clear_error():
    venv = make_group_vec_env(UNSEEDED, n_groups=2, group_size=3)
    with pytest.raises(ValueError, match=rf"group 0 \({UNSEEDED}\).*cannot reset reproducibly.*reset\(seed=\.\.\.\)"):
        venv.reset(0)


def test_metaworld_groups_need_one_benchmark_seed():
    pytest.importorskip("metaworld")
    from pfrl_gym.envs.metaworld import metaworld_env_id, register_metaworld_envs

    register_metaworld_envs()
    env_id = metaworld_env_id("reach-v3")
    venv = make_group_vec_env(env_id, n_groups=2, group_size=2, env_kwargs={"benchmark_seed": 1})
    state = group_rows(venv.reset(0)["state"], venv)
    assert (state == state[:, :1]).all() and not (state[0, 0] == state[1, 0]).all()
    mixed = [ActionChunkWrapper(gym.make(env_id, benchmark_seed=s), 1) for s in (0, 1)]
    with pytest.raises(ValueError, match="cannot reset reproducibly.*benchmark_seed"):
        GroupRolloutEnv(mixed, group_size=2).reset(0)


def test_step_masks_finished_envs():
    venv = make_group_vec_env(COUNTDOWN, n_groups=2, group_size=1, instruction=False)  # lengths 2 and 3
    ones = np.ones((2, 1), np.float32)
    venv.reset(0)
    venv.step(ones)
    obs, rewards, done, infos = venv.step(ones)
    np.testing.assert_array_equal(done, [True, False])
    obs, rewards, done, infos = venv.step(ones)
    np.testing.assert_array_equal(obs[:, 0], [0, 0])  # env 0 repeats its last observation
    np.testing.assert_array_equal(rewards, [0.0, 1.0])
    assert done.all() and not venv.active.any() and infos[0] == {}
    assert [env.unwrapped.step_calls for env in venv.envs] == [2, 3]
    with pytest.raises(ValueError, match="actions of shape"):
        venv.step(np.ones((3, 1)))


@pytest.mark.parametrize("chunk_size", [1, 2])
def test_collect_episodes_one_masked_episode_per_env(chunk_size):
    venv = make_group_vec_env(COUNTDOWN, n_groups=5, group_size=2, chunk_size=chunk_size, seed=1)
    lengths = 2 + (1 + np.arange(5)) % 5  # env steps per group: 3, 4, 5, 6, 2
    batch_sizes = []
    policy = random_policy(venv.action_dim)

    def policy_fn(obs):
        batch_sizes.append(len(obs["state"]))
        assert len(obs["state"]) == venv.active.sum() or not venv.active.any()  # the last call: terminals
        return policy(obs)

    episodes, stats = venv.collect_episodes(policy_fn, iteration=0)
    assert len(episodes) == venv.num_envs == 10
    for j, episode in enumerate(episodes):
        n_env_steps = int(lengths[j // 2])
        n_chunks = -(-n_env_steps // chunk_size)
        assert episode.env_index == j and episode.group == j // 2 and episode.seed == 1 + j // 2
        assert episode.env_steps == n_env_steps == venv.envs[j].unwrapped.step_calls  # never stepped after the end
        assert episode.episode_return == n_env_steps
        # per decision step: the chunk's summed env rewards (1 per env step here)
        np.testing.assert_array_equal(
            episode.rewards, [min(chunk_size, n_env_steps - chunk_size * t) for t in range(n_chunks)]
        )
        assert episode.num_steps == n_chunks
        assert episode.observations.shape == (n_chunks + 1, venv.flat_dim)
        assert episode.actions.shape == (n_chunks, venv.action_dim)
        np.testing.assert_allclose(episode.log_probs, episode.actions.sum(axis=1), rtol=1e-6)
        assert episode.features.shape == (n_chunks + 1, 3)  # h of the terminal too
        # flat layout [instruction ids, state]: the state's "steps left" goes n -> ... -> 0
        steps_left = episode.observations[:, -2]
        assert steps_left[0] == n_env_steps and steps_left[-1] == 0
        np.testing.assert_array_equal(episode.features[:, 0], steps_left)
        np.testing.assert_array_equal(
            episode.observations[:, :16], np.tile(tokenize_instruction("count down"), (n_chunks + 1, 1))
        )
    # one call per decision step on the active envs, then one on all terminals
    n_chunks_per_group = -(-lengths // chunk_size)
    expected = [2 * int((n_chunks_per_group > t).sum()) for t in range(n_chunks_per_group.max())]
    assert batch_sizes == expected + [10]
    assert stats.total_env_steps == 2 * lengths.sum()
    assert stats.mean_episode_length == pytest.approx(lengths.mean())


def test_collect_episodes_without_terminal_features_or_features():
    venv = make_group_vec_env(COUNTDOWN, n_groups=1, group_size=2, instruction=False)
    episodes, _ = venv.collect_episodes(random_policy(1), 0, terminal_features=False)
    assert episodes[0].features.shape == (episodes[0].num_steps, 3)

    def no_features(obs):
        return np.zeros((len(obs), 1)), np.zeros(len(obs)), None

    episodes, _ = venv.collect_episodes(no_features, 0)
    assert episodes[0].features is None
    trajectory = episodes[0].to_trajectory()
    assert trajectory.task == "countdown" and trajectory.num_steps == 2 and trajectory.info["source"] == "rollout"


class StopAt:
    """An EpisodeStopper ending env ``j`` at its decision step ``at[j]`` (and recording what it saw)."""

    def __init__(self, at: dict[int, int]):
        self.at, self.calls, self.tasks = at, {}, None

    def begin(self, tasks):
        self.tasks, self.calls = list(tasks), {}

    def __call__(self, index, features, observations):
        assert features.shape[0] == observations.shape[0] == len(index)
        stop = []
        for j in index.tolist():
            t = self.calls[j] = self.calls.get(j, -1) + 1
            stop.append(self.at.get(j) == t)
        return np.array(stop)


def test_a_stopper_ends_episodes_before_they_act_and_they_keep_no_success():
    venv = make_group_vec_env(COUNTDOWN, n_groups=2, group_size=2, seed=1)  # 3 and 4 env steps
    stopper = StopAt({0: 1, 3: 0})
    episodes, stats = venv.collect_episodes(random_policy(venv.action_dim), 0, stopper=stopper)
    assert stopper.tasks == ["countdown"] * 4
    assert [e.num_steps for e in episodes] == [1, 3, 4, 0]
    assert [e.env_steps for e in episodes] == [1, 3, 4, 0]
    assert [venv.envs[j].unwrapped.step_calls for j in range(4)] == [1, 3, 4, 0]  # never stepped after it
    assert episodes[0].observations.shape == (2, venv.flat_dim) and episodes[3].observations.shape == (1, venv.flat_dim)
    np.testing.assert_array_equal(episodes[0].observations[-1, -2], 2)  # terminal: where it was stopped
    assert episodes[0].features.shape == (2, 3)
    np.testing.assert_array_equal(stats.stopped, [[True, False], [False, True]])
    assert stats.as_dict()["rollout/stopped_early"] == 0.5
    assert stats.total_env_steps == 8
    _, plain = venv.collect_episodes(random_policy(venv.action_dim), 0)
    assert plain.stopped is None and "rollout/stopped_early" not in plain.as_dict()


def test_a_stopper_that_ends_every_episode_ends_the_iteration():
    venv = make_group_vec_env(COUNTDOWN, n_groups=1, group_size=2)
    episodes, stats = venv.collect_episodes(random_policy(venv.action_dim), 0, stopper=StopAt({0: 0, 1: 0}))
    assert [e.num_steps for e in episodes] == [0, 0] and stats.stopped.all() and stats.total_env_steps == 0


def test_policy_output_is_checked():
    venv = make_group_vec_env(COUNTDOWN, n_groups=1, group_size=2)
    with pytest.raises(ValueError, match="one action chunk per observation"):
        venv.collect_episodes(lambda obs: (np.zeros((1, 1)), np.zeros(1), None), 0)
    with pytest.raises(ValueError, match="tuple"):
        venv.collect_episodes(lambda obs: np.zeros((2, 1)), 0)


def test_success_stats_and_all_fail_groups():
    venv = make_group_vec_env(COUNTDOWN, n_groups=4, group_size=3, seed=2)  # every group lasts >= 2 steps
    outcome = np.array([[1, 1, 1], [0, 0, 0], [1, 0, 0], [0, 0, 0]], dtype=bool)

    def policy_fn(obs):
        index = np.flatnonzero(venv.active)
        signs = np.where(outcome.ravel()[index], 1.0, -1.0)
        return signs[:, None], np.zeros(len(index)), None

    episodes, stats = venv.collect_episodes(policy_fn, 0)
    np.testing.assert_array_equal(stats.successes, outcome)
    assert [episode.success for episode in episodes] == list(outcome.ravel())
    assert stats.success_rate == pytest.approx(4 / 12)
    assert stats.all_fail_groups == pytest.approx(0.5)
    assert stats.uniform_groups == pytest.approx(0.75)
    assert stats.as_dict()["rollout/all_fail_groups"] == pytest.approx(0.5)
    assert RolloutStats(np.ones((2, 2), bool), np.ones((2, 2))).all_fail_groups == 0.0


def test_success_is_read_from_a_custom_info_key():
    def positive(obs):
        return np.ones((len(obs), 1)), np.zeros(len(obs)), None

    kwargs = {"env_kwargs": {"success_key": "solved"}, "instruction": False}
    venv = make_group_vec_env(COUNTDOWN, n_groups=2, group_size=2, success_key="solved", **kwargs)
    assert venv.collect_episodes(positive, 0)[1].success_rate == 1.0
    with pytest.raises(ValueError, match="no success signal"):
        make_group_vec_env(COUNTDOWN, n_groups=1, group_size=2, **kwargs).collect_episodes(positive, 0)


def test_multi_task_groups_get_their_own_instruction():
    venv = make_group_vec_env([POINT_REACH, FAR_REACH], n_groups=4, group_size=2, chunk_size=5)
    tokens = group_rows(venv.reset(0)["instruction"], venv)
    for k, text in enumerate(["reach the goal", "reach the far corner"] * 2):
        assert (tokens[k] == tokenize_instruction(text)).all()
    episodes, _ = venv.collect_episodes(random_policy(venv.action_dim), 0)
    assert [episode.task for episode in episodes[::2]] == ["point-reach", "far-point-reach"] * 2
    assert episodes[2].instruction == "reach the far corner"
    explicit = make_group_vec_env([POINT_REACH, FAR_REACH], 2, 1, instruction=["go", "go far"])
    assert (explicit.reset(0)["instruction"][1] == tokenize_instruction("go far")).all()


def test_bad_configurations_raise():
    with pytest.raises(ValueError, match="n_groups=1 is smaller than the 2 tasks"):
        make_group_vec_env([POINT_REACH, FAR_REACH], n_groups=1, group_size=2)
    with pytest.raises(ValueError, match="group_size"):
        make_group_vec_env(POINT_REACH, n_groups=1, group_size=0)
    with pytest.raises(ValueError, match="one string per env id"):
        make_group_vec_env([POINT_REACH, FAR_REACH], 2, 1, instruction=["only one"])
    with pytest.raises(ValueError, match="no time limit"):
        GroupRolloutEnv([CountdownEnv(), CountdownEnv()], group_size=2)
    with pytest.raises(ValueError, match="observation space"):
        make_group_vec_env([POINT_REACH, COUNTDOWN], 2, 1, instruction=False)
    with pytest.raises(ValueError, match="group-major"):
        GroupRolloutEnv([gym.make(POINT_REACH)] * 3, group_size=2)
