"""ProgressRewardWrapper and its VecEnv form on PointReach, FetchReach and Meta-World."""

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from stable_baselines3.common.vec_env import DummyVecEnv

from pfrl_gym.envs import make_expert
from pfrl_gym.progress import ProgressField
from pfrl_gym.wrappers import ProgressRewardVecWrapper, ProgressRewardWrapper
from pfrl_gym.wrappers.progress_reward import ProgressShaper, default_task

POINT_REACH = "pfrl_gym/PointReach-v0"
SMALL_FIELD = dict(hidden_dim=64, seed=0)


@pytest.fixture(scope="module")
def pretrained_field(point_reach_demos) -> ProgressField:
    field = ProgressField(feature_dim=4, hidden_dim=128, seed=0)
    for trajectory in point_reach_demos:
        field.add(trajectory)
    for _ in range(400):
        field.update(batch_size=256)
    return field


def run_episode(env, policy, seed):
    obs, info = env.reset(seed=seed)
    infos, rewards = [info], []
    while True:
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        infos.append(info)
        rewards.append(reward)
        if terminated or truncated:
            return infos, np.array(rewards)


@pytest.mark.parametrize("mode", ["add", "replace", "info"])
def test_check_env_point_reach(mode):
    check_env(
        ProgressRewardWrapper(gym.make(POINT_REACH), mode=mode, field_kwargs=SMALL_FIELD),
        skip_render_check=True,
    )


def test_check_env_fetch_reach():
    gymnasium_robotics = pytest.importorskip("gymnasium_robotics")
    gym.register_envs(gymnasium_robotics)
    check_env(ProgressRewardWrapper(gym.make("FetchReach-v4"), field_kwargs=SMALL_FIELD), skip_render_check=True)


def test_check_env_metaworld_reach():
    check_env(
        ProgressRewardWrapper(gym.make("pfrl_gym/MetaWorld-reach-v3"), field_kwargs=SMALL_FIELD),
        skip_render_check=True,
    )


def test_expert_steps_get_more_advantage_than_random_steps(pretrained_field):
    env = ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, mode="info", learn=False)
    expert = make_expert(env, noise=0.0)
    rng = np.random.default_rng(0)
    expert_adv, random_adv = [], []
    for seed in range(100, 110):
        infos, _ = run_episode(env, expert.act, seed)
        expert_adv += [i["progress_advantage"] for i in infos[1:]]
        infos, _ = run_episode(env, lambda _: rng.uniform(-1, 1, 2).astype(np.float32), seed)
        random_adv += [i["progress_advantage"] for i in infos[1:]]
    assert all(i["progress_ready"] for i in infos[1:])
    assert np.mean(expert_adv) > np.mean(random_adv) + 0.3


def test_shaping_is_potential_based_identity(pretrained_field):
    env = ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, mode="add", scale=1.0, learn=False)
    rng = np.random.default_rng(1)
    infos, shaped = run_episode(env, lambda _: rng.uniform(-1, 1, 2).astype(np.float32), seed=3)
    env_rewards = np.array([i["env_reward"] for i in infos[1:]])
    values = np.array([i["progress_value"] for i in infos])
    steps = len(shaped)
    # sum_t (r_t + V(s_{t+1}) - V(s_t) - 1) telescopes to sum r + V(s_T) - V(s_0) - T
    assert shaped.sum() == pytest.approx(env_rewards.sum() + values[-1] - values[0] - steps, abs=1e-3)
    np.testing.assert_allclose(shaped - env_rewards, [i["progress_advantage"] for i in infos[1:]], atol=1e-6)


def test_modes_and_original_reward_kept(pretrained_field):
    policy = make_expert(gym.make(POINT_REACH), noise=0.0).act
    out = {}
    for mode in ("add", "replace", "info"):
        env = ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, mode=mode, scale=2.0, learn=False)
        out[mode] = run_episode(env, policy, seed=5)
    adv = np.array([i["progress_advantage"] for i in out["info"][0][1:]])
    env_reward = out["info"][1]
    np.testing.assert_allclose(out["add"][1], env_reward + 2.0 * adv, atol=1e-5)
    np.testing.assert_allclose(out["replace"][1], 2.0 * adv, atol=1e-5)
    assert "env_reward" not in out["info"][0][-1] and out["replace"][0][-1]["env_reward"] == env_reward[-1]


def test_frozen_field_is_deterministic(pretrained_field):
    before = [p.clone() for p in pretrained_field.target_head.parameters()]
    runs = []
    for _ in range(2):
        env = ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, learn=False)
        runs.append(run_episode(env, make_expert(env, noise=0.5, seed=0).act, seed=9))
    np.testing.assert_array_equal(runs[0][1], runs[1][1])
    assert all((a == b).all() for a, b in zip(before, pretrained_field.target_head.parameters(), strict=True))


def test_prototype_goal_not_ready_until_a_success():
    env = ProgressRewardWrapper(gym.make(POINT_REACH), field_kwargs=SMALL_FIELD, gradient_steps=5, batch_size=32)
    infos, _ = run_episode(env, make_expert(env, noise=0.0).act, seed=0)
    assert not any(i["progress_ready"] for i in infos) and all(i["progress_advantage"] == 0 for i in infos[1:])
    assert env.progress_field.buffer.num_added == 1 and env.progress_field.prototype_ready("point-reach")
    infos, _ = run_episode(env, make_expert(env, noise=0.0).act, seed=1)
    assert all(i["progress_ready"] for i in infos)


def test_online_learning_schedule():
    env = ProgressRewardWrapper(
        gym.make(POINT_REACH), field_kwargs=SMALL_FIELD, update_every=2, gradient_steps=3, batch_size=16
    )
    policy = make_expert(env, noise=0.3, seed=0).act
    for seed in range(4):
        run_episode(env, policy, seed)
    assert env.progress_field.buffer.num_added == 4
    assert env.progress_field.num_updates == 6


def test_updates_per_step_schedule_counts_env_steps_after_learning_starts():
    env = ProgressRewardWrapper(
        gym.make(POINT_REACH), field_kwargs=SMALL_FIELD, updates_per_step=0.25, learning_starts=2, batch_size=16
    )
    policy = make_expert(env, noise=0.3, seed=0).act
    lengths, updates = [], []
    for seed in range(4):
        lengths.append(len(run_episode(env, policy, seed)[1]))
        updates.append(env.progress_field.num_updates)
    # the first episode's steps come before learning_starts and buy nothing; after it, a quarter
    # update per step, the fraction carried from one round to the next
    expected = [0] + [int(0.25 * sum(lengths[1:k])) for k in range(2, 5)]
    assert updates == expected and updates[-1] > 0


def test_updates_per_step_counts_the_steps_of_every_env():
    n_envs = 2
    venv = ProgressRewardVecWrapper(
        DummyVecEnv([lambda: gym.make(POINT_REACH)] * n_envs),
        field_kwargs=SMALL_FIELD,
        updates_per_step=0.5,
        batch_size=16,
    )
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(0)
    last_finish = None
    for t in range(1, 121):
        if venv.step(rng.uniform(-1, 1, (n_envs, 2)).astype(np.float32))[2].any():
            last_finish = t
    assert last_finish is not None
    assert venv.progress_field.num_updates == int(0.5 * n_envs * last_finish)


def test_updates_per_step_must_be_positive():
    with pytest.raises(ValueError, match="updates_per_step must be positive"):
        ProgressRewardWrapper(gym.make(POINT_REACH), updates_per_step=0)


def test_hindsight_relabelling_of_failed_goal_env_episodes():
    gymnasium_robotics = pytest.importorskip("gymnasium_robotics")
    gym.register_envs(gymnasium_robotics)
    env = ProgressRewardWrapper(gym.make("FetchReach-v4"), field_kwargs=SMALL_FIELD, gradient_steps=2, batch_size=32)
    rng = np.random.default_rng(0)
    failures = 0
    for seed in range(3):
        infos, _ = run_episode(env, lambda _: rng.uniform(-1, 1, 4).astype(np.float32), seed)
        failures += not infos[-1]["is_success"]
        assert all(i["progress_ready"] for i in infos)  # the desired goal is always there
    stored = env.progress_field.buffer.trajectories()
    assert failures > 0 and len(stored) == 3
    assert all(success for _, success, _ in stored)  # failures relabelled as reaching where they ended
    assert stored[0][0].shape[1] == 3  # achieved_goal features
    assert "con" not in env.progress_field.losses and "stitch" in env.progress_field.losses
    assert env.progress_field.config.success_targets == "upper"  # hindsight counts only bound the distance


class _NaNAfter(gym.Wrapper):
    def __init__(self, env, bad_step):
        super().__init__(env)
        self.bad_step, self.t = bad_step, 0

    def reset(self, **kwargs):
        self.t = 0
        return self.env.reset(**kwargs)

    def step(self, action):
        obs, *rest = self.env.step(action)
        self.t += 1
        return (np.full_like(obs, np.nan) if self.t == self.bad_step else obs), *rest


def test_nan_observation_names_step_and_env():
    venv = DummyVecEnv([lambda: gym.make(POINT_REACH), lambda: _NaNAfter(gym.make(POINT_REACH), 3)])
    venv = ProgressRewardVecWrapper(venv, field_kwargs=SMALL_FIELD)
    venv.reset()
    with pytest.raises(ValueError, match=r"env 1 at step 2"):
        for _ in range(3):
            venv.step(np.zeros((2, 2), np.float32))


class _NoSuccessInfo(gym.Wrapper):
    def step(self, action):
        obs, reward, terminated, truncated, _ = self.env.step(action)
        return obs, reward, terminated, truncated, {}


def test_missing_success_signal_raises_at_first_step():
    env = ProgressRewardWrapper(_NoSuccessInfo(gym.make(POINT_REACH)), field_kwargs=SMALL_FIELD)
    env.reset(seed=0)
    with pytest.raises(ValueError, match="success_key="):
        env.step(np.zeros(2, np.float32))
    env = ProgressRewardWrapper(gym.make(POINT_REACH), field_kwargs=SMALL_FIELD, success_key="distance")
    env.reset(seed=0)
    env.step(np.zeros(2, np.float32))  # any info key can be named


def test_learn_false_needs_a_field():
    with pytest.raises(ValueError, match="pretrained progress_field"):
        ProgressRewardWrapper(gym.make(POINT_REACH), learn=False)


def test_field_loaded_from_path(pretrained_field, tmp_path):
    pretrained_field.save(tmp_path / "pf.pt")
    env = ProgressRewardWrapper(gym.make(POINT_REACH), tmp_path / "pf.pt", learn=False)
    reference = ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, learn=False)
    policy = make_expert(env, noise=0.0).act
    np.testing.assert_array_equal(run_episode(env, policy, 2)[1], run_episode(reference, policy, 2)[1])


def test_vec_wrapper_matches_single_env_wrapper_across_episode_ends(pretrained_field):
    n_envs, steps = 3, 120  # several episodes per env, so terminal observations are exercised
    venv = ProgressRewardVecWrapper(
        DummyVecEnv([lambda: gym.make(POINT_REACH)] * n_envs), pretrained_field, learn=False
    )
    venv.seed(0)
    venv.reset()
    rng = np.random.default_rng(0)
    actions = rng.uniform(-1, 1, (steps, n_envs, 2)).astype(np.float32)
    vec_rewards = np.array([venv.step(a)[1] for a in actions])
    for i in range(n_envs):
        env = ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, learn=False)
        env.reset(seed=i)
        rewards = []
        for t in range(steps):
            _, reward, terminated, truncated, _ = env.step(actions[t, i])
            rewards.append(reward)
            if terminated or truncated:
                env.reset()  # DummyVecEnv resets unseeded after the first episode
        # after the first episode the envs' RNG streams continue identically in both forms
        np.testing.assert_allclose(vec_rewards[:, i], rewards, atol=1e-5)


@pytest.mark.parametrize("gamma", [1.0, 0.97])
def test_one_env_step_matches_the_n_env_step(pretrained_field, gamma):
    """``step_one`` (the one-env wrapper's scalar path) writes what ``on_step`` writes, to float32 rounding."""
    env = gym.make(POINT_REACH)
    scalar, batched = (
        ProgressShaper(env.observation_space, 1, pretrained_field, gamma=gamma, learn=False, task=default_task(env))
        for _ in range(2)
    )
    ready_steps = 0
    policy = make_expert(env, noise=0.5, seed=0).act
    obs, _ = env.reset(seed=0)
    scalar.on_reset([obs], np.array([0]))
    batched.on_reset([obs], np.array([0]))
    for _ in range(40):
        obs, reward, terminated, truncated, info = env.step(policy(obs))
        done = terminated or truncated
        info_a, info_b = dict(info), dict(info)
        shaped_a = scalar.step_one(obs, np.float64(reward) + 0.1, done, info_a)
        shaped_b = batched.on_step([obs], np.array([np.float64(reward) + 0.1]), np.array([done]), [info_b])[0]
        assert list(info_a) == list(info_b) and type(shaped_a) is float
        for key in info_b:
            assert info_a[key] == pytest.approx(info_b[key], rel=1e-6, abs=5e-5), key  # float32 ulps of V
        assert shaped_a == pytest.approx(float(shaped_b), rel=1e-6, abs=5e-5)
        ready_steps += info_b["progress_ready"]
        if done:
            break
    assert ready_steps > 5  # the prototype goal exists: the values and advantages compared are the field's


def test_sb3_ppo_and_sac_train_on_wrapped_env():
    from stable_baselines3 import PPO, SAC

    env = ProgressRewardWrapper(gym.make(POINT_REACH), field_kwargs=SMALL_FIELD, gradient_steps=5, batch_size=64)
    PPO("MlpPolicy", env, n_steps=512, batch_size=128, n_epochs=1, seed=0, device="cpu").learn(1024)
    assert env.progress_field.buffer.num_added > 10
    env = ProgressRewardWrapper(gym.make(POINT_REACH), field_kwargs=SMALL_FIELD, gradient_steps=5, batch_size=64)
    SAC("MlpPolicy", env, learning_starts=500, batch_size=32, seed=0, device="cpu").learn(1000)
    assert env.progress_field.num_updates > 0


def _randomised_head(feature_dim: int, hidden_dim: int, seed: int):
    """A ProgressFieldHead whose LayerNorm affines are not the identity (folding them must matter)."""
    import torch

    from pfrl_gym.progress.head import ProgressFieldHead

    torch.manual_seed(seed)
    head = ProgressFieldHead(feature_dim, 32, hidden_dim)
    with torch.no_grad():
        for module in head.modules():
            if isinstance(module, torch.nn.LayerNorm):
                module.weight.uniform_(0.5, 1.5)
                module.bias.uniform_(-0.3, 0.3)
    return head


def test_numpy_head_matches_torch_head():
    import torch

    from pfrl_gym.progress.numpy_head import NumpyResidualMLP

    head = _randomised_head(feature_dim=7, hidden_dim=48, seed=3)
    features = np.random.default_rng(0).normal(0, 3, (5, 7)).astype(np.float32)
    with torch.no_grad():
        expected = head.embed(torch.as_tensor(features)).numpy()
    np.testing.assert_allclose(NumpyResidualMLP(head.phi)(features), expected, atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(NumpyResidualMLP(head.phi)(features[:1]), expected[:1], atol=1e-5, rtol=1e-5)
    np.testing.assert_allclose(NumpyResidualMLP(head.phi)(features[2]), expected[2], atol=1e-5, rtol=1e-5)


def _prototype_value(field: ProgressField, states: np.ndarray, task) -> np.ndarray:
    import torch

    with torch.no_grad():
        z = field.target_head.embed(torch.as_tensor(states, dtype=torch.float32))
        return field.target_head.score(z, field.prototypes.get(field.task_index(task))).numpy()


def test_wrapper_values_follow_the_torch_field_through_updates():
    """The numpy snapshot gives the torch head's values, and is rebuilt after every field update."""
    env = ProgressRewardWrapper(gym.make(POINT_REACH), field_kwargs=SMALL_FIELD, gradient_steps=5, batch_size=32)
    policy = make_expert(env, noise=0.3, seed=0).act
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        terminated = truncated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(policy(obs))
            if info["progress_ready"] and not (terminated or truncated):  # an episode's end updates the field
                expected = _prototype_value(env.progress_field, obs[None], env.shaper.task)[0]
                assert info["progress_value"] == pytest.approx(expected, abs=1e-4)
    # the third episode read a snapshot taken after the second round of updates
    assert env.progress_field.num_updates == 15 and env.shaper._field_snapshot.num_updates == 10


@pytest.mark.parametrize("learn", [False, True])
def test_goal_env_wrapper_values_match_the_torch_field(learn):
    """Each step's value is the torch field's, with the goal embedding cached per episode and field update."""
    gym.register_envs(pytest.importorskip("gymnasium_robotics"))
    field = ProgressField(feature_dim=3, hidden_dim=64, seed=0, losses=("td", "step", "sub"))
    field.add_trajectory(np.random.default_rng(0).normal(size=(12, 3)).astype(np.float32), success=True)
    field.update(batch_size=16)
    env = ProgressRewardWrapper(
        gym.make("FetchReach-v4", max_episode_steps=10), field, learn=learn, gradient_steps=3, batch_size=16
    )
    env.action_space.seed(0)
    for seed in range(3):  # a new goal per episode; with learn=True the field changes at each episode's end
        obs, info = env.reset(seed=seed)
        for t in range(9):  # the 10th step ends the episode and updates the field after its value is read
            if seed == 1 and t == 4:
                field.update(batch_size=16)  # mid-episode, from outside: the cached goal embedding is stale
            obs, _, _, _, info = env.step(env.action_space.sample())
            expected = field.value(obs["achieved_goal"][None], obs["desired_goal"][None], target=True)[0]
            assert info["progress_value"] == pytest.approx(expected, abs=1e-4)
        env.step(env.action_space.sample())
    assert field.num_updates == (2 + 3 * 3 if learn else 2)


#: the potential each ``potential=`` option should shape with, written out from the docs (gamma 0.9)
HAND_POTENTIALS = {
    "distance": lambda values: values,
    "discounted": lambda values: -(1 - 0.9 ** np.maximum(-values, 0)) / (1 - 0.9),
}


@pytest.mark.parametrize("potential", list(HAND_POTENTIALS))
def test_discounted_shaping_is_potential_based_identity(pretrained_field, potential):
    gamma = 0.9
    env = ProgressRewardWrapper(
        gym.make(POINT_REACH), pretrained_field, mode="add", gamma=gamma, potential=potential, learn=False
    )
    rng = np.random.default_rng(2)
    infos, shaped = run_episode(env, lambda _: rng.uniform(-1, 1, 2).astype(np.float32), seed=4)
    env_rewards = np.array([i["env_reward"] for i in infos[1:]])
    potentials = HAND_POTENTIALS[potential](np.array([i["progress_value"] for i in infos]))
    steps = len(shaped)
    discounts = gamma ** np.arange(steps)
    # sum_t gamma^t (r_t + gamma Phi(s_{t+1}) - Phi(s_t) - 1)
    #   = sum_t gamma^t r_t + gamma^T Phi(s_T) - Phi(s_0) - (1 - gamma^T) / (1 - gamma)
    expected = (
        discounts @ env_rewards + gamma**steps * potentials[-1] - potentials[0] - (1 - gamma**steps) / (1 - gamma)
    )
    assert discounts @ shaped == pytest.approx(expected, abs=1e-3)
    with pytest.raises(ValueError, match="gamma"):
        ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, gamma=0.0)
    with pytest.raises(ValueError, match="potential"):
        ProgressRewardWrapper(gym.make(POINT_REACH), pretrained_field, potential="exponential")


@pytest.mark.parametrize("gamma", [0.9, 1.0])
def test_discounted_potential_gives_zero_advantage_along_a_shortest_path(gamma):
    shaper = ProgressShaper(gym.spaces.Box(-1, 1, (2,)), gamma=gamma, potential="discounted")
    distances = np.arange(6.0, -1.0, -1.0)  # a path that closes one step of distance per step
    advantages = shaper._advantage(-distances[:-1], -distances[1:])
    np.testing.assert_allclose(advantages, 0.0, atol=1e-9)
    # standing still costs gamma^d (1 at gamma = 1, the paper's -1 per step), stepping away gamma^d (1 + gamma)
    d = distances[:-1]
    np.testing.assert_allclose(shaper._advantage(-d, -d), -(gamma**d), rtol=1e-9)
    np.testing.assert_allclose(shaper._advantage(-d, -(d + 1)), -(gamma**d) * (1 + gamma), rtol=1e-9)
    # at gamma = 1 it is the field's own V; a slightly positive V (field noise) counts as 0 steps
    assert shaper.potential_of(np.array([0.3]))[0] == pytest.approx(0.0 if gamma < 1 else 0.3)


@pytest.fixture(scope="module")
def robotics_envs() -> None:
    """gymnasium-robotics' envs (FetchReach) registered, whichever test of the module runs first."""
    gym.register_envs(pytest.importorskip("gymnasium_robotics"))


@pytest.fixture(scope="module")
def fetch_field(robotics_envs) -> ProgressField:
    env = gym.make("FetchReach-v4")
    field = ProgressField(feature_dim=3, hidden_dim=64, seed=0, losses=("td", "step", "sub"))
    rng = np.random.default_rng(0)
    for seed in range(3):
        obs, _ = env.reset(seed=seed)
        goals = [obs["achieved_goal"]]
        for _ in range(20):
            obs, *_ = env.step(rng.uniform(-1, 1, 4).astype(np.float32))
            goals.append(obs["achieved_goal"])
        field.add_trajectory(np.array(goals, np.float32), success=True)
    for _ in range(30):
        field.update(batch_size=64)
    return field


def _fetch_transitions(env, steps: int):
    obs, _ = env.reset(seed=0)
    achieved, infos, rewards, goals = [], [], [], []
    for _ in range(steps):
        obs, reward, _, _, info = env.step(env.action_space.sample())
        achieved.append(obs["achieved_goal"])
        goals.append(obs["desired_goal"])
        infos.append(info)
        rewards.append(reward)
    return np.array(achieved), np.array(goals), infos, np.array(rewards, np.float32)


def test_relabelled_goal_reward_equals_a_fresh_evaluation(fetch_field):
    gamma, scale = 0.95, 0.5
    env = ProgressRewardWrapper(gym.make("FetchReach-v4"), fetch_field, gamma=gamma, scale=scale, learn=False)
    env.action_space.seed(0)
    achieved, goals, infos, step_rewards = _fetch_transitions(env, 12)
    # the episode's own goal: compute_reward gives the reward the step gave
    np.testing.assert_allclose(env.compute_reward(achieved, goals, infos), step_rewards, atol=1e-4)
    # a relabelled goal: the env's reward for it plus scale * (-1 + gamma V(ag', g') - V(ag, g'))
    new_goals = np.random.default_rng(1).normal(achieved, 0.05).astype(np.float32)
    previous = np.stack([info["progress_achieved_goal"] for info in infos])
    advantage = (
        -1.0
        + gamma * fetch_field.value(achieved, new_goals, target=True)
        - fetch_field.value(previous, new_goals, target=True)
    )
    expected = env.unwrapped.compute_reward(achieved, new_goals, infos) + scale * advantage
    np.testing.assert_allclose(env.compute_reward(achieved, new_goals, infos), expected, atol=1e-4)
    assert env.compute_reward(achieved[3], new_goals[3], infos[3]) == pytest.approx(expected[3], abs=1e-4)
    with pytest.raises(ValueError, match="copy_info_dict=True"):
        env.compute_reward(achieved, new_goals, [{} for _ in infos])


def test_vec_wrapper_compute_reward_matches_the_one_env_wrapper(fetch_field):
    env = ProgressRewardWrapper(gym.make("FetchReach-v4"), fetch_field, gamma=0.98, learn=False)
    env.action_space.seed(0)
    achieved, goals, infos, _ = _fetch_transitions(env, 8)
    venv = ProgressRewardVecWrapper(
        DummyVecEnv([lambda: gym.make("FetchReach-v4")]), fetch_field, gamma=0.98, learn=False
    )
    shuffled = goals[::-1].copy()
    (vec_rewards,) = venv.env_method("compute_reward", achieved, shuffled, infos, indices=[0])
    np.testing.assert_allclose(vec_rewards, env.compute_reward(achieved, shuffled, infos), atol=1e-5)
    assert venv.env_method("get_wrapper_attr", "spec")[0].id == "FetchReach-v4"


def test_sac_with_her_replay_buffer_trains_on_the_wrapped_fetch_reach(monkeypatch, robotics_envs):
    from stable_baselines3 import SAC
    from stable_baselines3.her import HerReplayBuffer

    from pfrl_gym.wrappers.progress_reward import ProgressShaper

    calls = []
    relabel = ProgressShaper.relabelled_rewards
    monkeypatch.setattr(
        ProgressShaper, "relabelled_rewards", lambda self, *args: calls.append(len(args[0])) or relabel(self, *args)
    )
    env = ProgressRewardWrapper(
        gym.make("FetchReach-v4"), field_kwargs=SMALL_FIELD, gamma=0.99, gradient_steps=5, batch_size=32
    )
    model = SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=HerReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=4, goal_selection_strategy="future", copy_info_dict=True),
        learning_starts=100,
        batch_size=32,
        seed=0,
        device="cpu",
    )
    model.learn(300)
    assert env.progress_field.num_updates > 0 and calls and all(n > 0 for n in calls)


def _sac_on_fetch_reach(env, n_sampled_goal: int, learning_starts: int):
    from stable_baselines3 import SAC

    from pfrl_gym.wrappers import ProgressReplayBuffer

    return SAC(
        "MultiInputPolicy",
        env,
        replay_buffer_class=ProgressReplayBuffer,
        replay_buffer_kwargs=dict(n_sampled_goal=n_sampled_goal),
        learning_starts=learning_starts,
        batch_size=32,
        seed=0,
        device="cpu",
    )


def test_progress_replay_buffer_scores_stored_transitions_with_the_current_field(robotics_envs):
    field = ProgressField(feature_dim=3, **SMALL_FIELD, losses=("td", "step", "sub"))
    env = ProgressRewardWrapper(gym.make("FetchReach-v4"), field, gamma=0.99, learn=False)
    model = _sac_on_fetch_reach(env, n_sampled_goal=0, learning_starts=10_000)  # collects, never trains
    model.learn(100)
    buffer, rows, first_env = model.replay_buffer, np.arange(0, 100, 7), np.zeros(15, dtype=np.int64)
    stored = buffer.rewards[rows, 0].copy()
    # nothing changed since the steps were taken: the re-scored reward is the one each step gave
    np.testing.assert_allclose(buffer._get_real_samples(rows, first_env).rewards.numpy().ravel(), stored, atol=1e-4)
    # the field learns: the stored rewards are stale, the sampled ones are the wrapper's reward now
    field.add_trajectory(buffer.next_observations["achieved_goal"][:50, 0], success=True)
    for _ in range(20):
        field.update(batch_size=32)
    fresh = buffer._get_real_samples(rows, first_env).rewards.numpy().ravel()
    now = env.compute_reward(
        buffer.next_observations["achieved_goal"][rows, 0],
        buffer.observations["desired_goal"][rows, 0],
        list(buffer.infos[rows, 0]),
    )
    np.testing.assert_allclose(fresh, now, atol=1e-5)
    assert np.abs(fresh - stored).max() > 1e-3


def test_progress_replay_buffer_without_relabelling_trains_sac_and_keeps_the_infos(robotics_envs):
    env = ProgressRewardWrapper(
        gym.make("FetchReach-v4"), field_kwargs=SMALL_FIELD, gamma=0.99, gradient_steps=5, batch_size=32
    )
    model = _sac_on_fetch_reach(env, n_sampled_goal=0, learning_starts=100)
    model.learn(200)  # every sampled batch is real transitions only (the relabelled share is empty)
    assert model.replay_buffer.her_ratio == 0 and env.progress_field.num_updates > 0
    from pfrl_gym.wrappers import ProgressReplayBuffer

    with pytest.raises(ValueError, match="copy_info_dict"):
        ProgressReplayBuffer(
            100, env.observation_space, env.action_space, env=DummyVecEnv([lambda: env]), copy_info_dict=False
        )
