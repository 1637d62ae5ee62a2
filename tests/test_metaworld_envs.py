"""Meta-World v3 adapter envs (pfrl_gym/MetaWorld-*) and their scripted experts."""

from __future__ import annotations

import subprocess
import sys
import warnings

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

from pfrl_gym.envs import make_expert
from pfrl_gym.envs.metaworld import (
    METAWORLD_HORIZON,
    METAWORLD_INSTRUCTIONS,
    METAWORLD_TASKS,
    MT10_TASKS,
    NUM_VARIATIONS,
    MetaWorldEnv,
    MetaWorldExpert,
    benchmark_tasks,
    metaworld_env_id,
    register_metaworld_envs,
    task_variations,
)
from pfrl_gym.envs.point_reach import PointReachEnv

REACH_ID = "pfrl_gym/MetaWorld-reach-v3"


@pytest.fixture(scope="module", autouse=True)
def _registered() -> None:
    register_metaworld_envs()


def make_reach(**kwargs) -> gym.Env:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # gymnasium's checker warns about the infinite object bounds
        return gym.make(REACH_ID, **kwargs)


def rollout(env: gym.Env, actions: np.ndarray, **reset_kwargs) -> tuple[np.ndarray, np.ndarray]:
    obs, _ = env.reset(**reset_kwargs)
    observations, rewards = [obs], []
    for action in actions:
        obs, reward, _, _, _ = env.step(action)
        observations.append(obs)
        rewards.append(reward)
    return np.stack(observations), np.array(rewards)


def test_task_lists_match_metaworld():
    import metaworld
    from metaworld.env_dict import MT10_V3, MT50_V3
    from metaworld.policies import ENV_POLICY_MAP
    from metaworld.sawyer_xyz_env import SawyerXYZEnv

    assert METAWORLD_TASKS == tuple(metaworld.MT1.ENV_NAMES) == tuple(MT50_V3)
    assert len(METAWORLD_TASKS) == 50
    assert MT10_TASKS == tuple(MT10_V3)
    assert set(ENV_POLICY_MAP) == set(METAWORLD_TASKS)
    assert NUM_VARIATIONS == metaworld._N_GOALS
    assert METAWORLD_HORIZON == SawyerXYZEnv.max_path_length
    assert tuple(METAWORLD_INSTRUCTIONS) == METAWORLD_TASKS
    instructions = list(METAWORLD_INSTRUCTIONS.values())
    assert all(text and text == text.strip() for text in instructions)
    assert len(set(instructions)) == len(instructions), "two tasks share one instruction"
    for task in METAWORLD_TASKS:
        assert gym.spec(metaworld_env_id(task)).max_episode_steps == METAWORLD_HORIZON


def test_registration_does_not_import_metaworld():
    code = (
        "import sys, gymnasium as gym\n"
        "from pfrl_gym.envs.metaworld import register_metaworld_envs, METAWORLD_TASKS\n"
        "register_metaworld_envs()\n"
        "assert all(f'pfrl_gym/MetaWorld-{t}' in gym.registry for t in METAWORLD_TASKS)\n"
        "assert 'metaworld' not in sys.modules, 'registration imported metaworld'\n"
    )
    subprocess.run([sys.executable, "-c", code], check=True, timeout=120)


def test_check_env_passes():
    env = make_reach()
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        check_env(env.unwrapped)
    assert env.unwrapped.task_name == "reach-v3"
    assert env.unwrapped.instruction == "reach the goal"
    assert task_variations(env) == 50
    env.close()


def test_meta_world_own_space_is_fixed():
    # Meta-World's declared space keeps the goal-hidden bounds (goal == 0); ours holds the goal.
    env = make_reach()
    inner_space = env.unwrapped._env.observation_space
    for task_idx in range(5):
        obs, _ = env.reset(options={"task_idx": task_idx})
        assert env.observation_space.contains(obs)
        assert not inner_space.contains(obs.astype(np.float64))
        assert np.all(obs[-3:] != 0.0)
    env.close()


def test_seeded_reset_is_reproducible():
    env = make_reach()
    obs_a, info_a = env.reset(seed=3)
    obs_b, info_b = env.reset(seed=3)
    assert obs_a.dtype == np.float32 and np.array_equal(obs_a, obs_b)
    assert info_a["task_idx"] == info_b["task_idx"] == 3
    obs_wrapped, info_wrapped = env.reset(seed=53)
    assert info_wrapped["task_idx"] == 3 and np.array_equal(obs_wrapped, obs_a)
    obs_other, info_other = env.reset(seed=4)
    assert info_other["task_idx"] == 4 and not np.array_equal(obs_other, obs_a)
    env.close()


def test_separate_envs_give_identical_rollouts():
    actions = np.random.default_rng(0).uniform(-1, 1, size=(40, 4)).astype(np.float32)
    first = make_reach()
    rollout(first, actions, seed=11)  # leave physics state behind, then roll out variation 3
    obs_first, rewards_first = rollout(first, actions, seed=3)
    benchmark_tasks.cache_clear()  # the second env draws its 50 variations anew
    second = make_reach()
    obs_second, rewards_second = rollout(second, actions, seed=3)
    assert np.array_equal(obs_first, obs_second)
    assert np.array_equal(rewards_first, rewards_second)
    assert not np.array_equal(obs_first[0], obs_first[-1]), "the actions should move the arm"
    first.close()
    second.close()


def test_benchmark_seed_selects_the_variations():
    default, reseeded = make_reach(), make_reach(benchmark_seed=1)
    obs_default, _ = default.reset(options={"task_idx": 0})
    obs_reseeded, _ = reseeded.reset(options={"task_idx": 0})
    assert not np.array_equal(obs_default, obs_reseeded)
    default.close()
    reseeded.close()


def test_task_idx_option():
    env = make_reach()
    for task_idx in (0, 17, 49):
        obs_option, info = env.reset(options={"task_idx": task_idx})
        assert info["task_idx"] == task_idx == env.unwrapped.task_idx
        obs_seed, _ = env.reset(seed=task_idx)
        assert np.array_equal(obs_option, obs_seed)
    obs_both, info_both = env.reset(seed=5, options={"task_idx": np.int64(8)})
    assert info_both["task_idx"] == 8
    for bad in (50, -1, 1.5, True, "3"):
        with pytest.raises(ValueError, match="task_idx"):
            env.reset(options={"task_idx": bad})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"task_id": 3})
    env.close()


def test_unseeded_reset_draws_from_the_env_rng():
    env = make_reach()

    def draws() -> list[int]:
        env.reset(seed=123)
        return [env.reset()[1]["task_idx"] for _ in range(10)]

    first = draws()
    assert first == draws()
    assert len(set(first)) > 1
    env.close()


def test_expert_succeeds_and_terminates_on_reach():
    env = make_reach()
    expert = make_expert(env, noise=0.0, seed=0)
    assert isinstance(expert.expert, MetaWorldExpert)
    obs, info = env.reset(seed=0)
    expert.reset(obs, info)
    assert info["is_success"] is False
    steps, terminated, truncated = 0, False, False
    while not (terminated or truncated):
        obs, reward, terminated, truncated, info = env.step(expert.act(obs))
        steps += 1
        assert type(info["is_success"]) is bool
        assert info["is_success"] == (info["success"] == 1.0)
        assert env.observation_space.contains(obs)
    assert terminated and not truncated and info["is_success"]
    assert steps < 150, f"reach expert needed {steps} steps"
    assert 0.0 < reward <= 10.0  # dense Meta-World reward
    env.close()


def test_relative_positions_append_goal_and_object_minus_hand_and_the_expert_still_succeeds():
    plain, relative = make_reach(), make_reach(relative_positions=True)
    obs, _ = plain.reset(seed=3)
    extended, _ = relative.reset(seed=3)
    assert relative.observation_space.shape == (48,)
    np.testing.assert_array_equal(extended[:39], obs)
    hand, obj, goal = obs[0:3], obs[4:7], obs[36:39]
    np.testing.assert_allclose(extended[39:], np.concatenate([goal - hand, obj - hand, goal - obj]), atol=1e-6)
    assert relative.observation_space.contains(extended)
    expert = make_expert(relative, noise=0.0, seed=0)
    expert.reset(extended, {})
    terminated = truncated = False
    while not (terminated or truncated):
        extended, _, terminated, truncated, info = relative.step(expert.act(extended))
        assert relative.observation_space.contains(extended)
    assert terminated and info["is_success"]  # the expert reads the 39 Meta-World numbers, not the extras
    plain.close()
    relative.close()


def test_sparse_reward_without_termination():
    env = make_reach(reward_type="sparse", terminate_on_success=False)
    expert = make_expert(env)
    obs, info = env.reset(seed=1)
    expert.reset(obs, info)
    rewards, successes = [], []
    for _ in range(150):
        obs, reward, terminated, _, info = env.step(expert.act(obs))
        assert not terminated
        rewards.append(reward)
        successes.append(info["is_success"])
    assert any(successes) and not successes[0]
    assert rewards == [1.0 if success else 0.0 for success in successes]
    env.close()


def test_single_truncation_at_the_horizon():
    env = make_reach(terminate_on_success=False)
    env.reset(seed=0)
    truncations = []
    for _ in range(METAWORLD_HORIZON):
        _, _, terminated, truncated, info = env.step(np.zeros(4, dtype=np.float32))
        assert not terminated and not info["is_success"]  # the hand stays away from the goal
        truncations.append(truncated)
    assert truncations[-1] and not any(truncations[:-1])
    env.close()


def test_rgb_array_render():
    env = make_reach(render_mode="rgb_array", width=48, height=32)
    env.reset(seed=0)
    try:
        frame = env.render()
    except RuntimeError as error:
        env.close()
        pytest.skip(f"no offscreen OpenGL here: {error}")
    assert frame.shape == (32, 48, 3) and frame.dtype == np.uint8
    assert frame.std() > 0
    env.close()


def test_bad_arguments_raise_clear_errors():
    with pytest.raises(ValueError, match="unknown Meta-World task"):
        MetaWorldEnv("reach-v2")
    with pytest.raises(ValueError, match="reward_type"):
        MetaWorldEnv("reach-v3", reward_type="shaped")
    with pytest.raises(ValueError, match="benchmark_seed"):
        MetaWorldEnv("reach-v3", benchmark_seed=None)
    with pytest.raises(ValueError, match="render_mode"):
        MetaWorldEnv("reach-v3", render_mode="human")
    env = make_reach()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(3))
    env.close()
    with pytest.raises(ValueError, match="num_variations"):
        task_variations(PointReachEnv())
    with pytest.raises(ValueError, match="MetaWorldEnv"):
        MetaWorldExpert(PointReachEnv())


@pytest.mark.parametrize("task", ["basketball-v3", "pick-place-v3", "hand-insert-v3"])
def test_the_fast_contact_check_gives_meta_worlds_rewards_bit_for_bit(task):
    """touching_object without the Python contact loop: same grasp flags and rewards as Meta-World's own."""
    from metaworld.sawyer_xyz_env import SawyerXYZEnv

    fast, original = (gym.make(metaworld_env_id(task), terminate_on_success=False) for _ in range(2))
    sawyer = original.unwrapped._env
    del sawyer.touching_object  # back to Meta-World's method
    expert = make_expert(fast, noise=0.3, seed=0)  # noisy grasps: contacts come and go
    obs, info = fast.reset(seed=3)
    original.reset(seed=3)
    expert.reset(obs, info)
    grasped = 0
    for _ in range(200):
        action = expert.act(obs)
        obs, reward, *_ = fast.step(action)
        obs_original, reward_original, *_ = original.step(action)
        assert reward == reward_original and np.array_equal(obs, obs_original)
        for geom_id in np.unique(sawyer.data.contact.geom):  # every geom in contact, the task's object among them
            touching = SawyerXYZEnv.touching_object(sawyer, int(geom_id))
            assert fast.unwrapped._env.touching_object(int(geom_id)) == touching
            grasped += touching
    assert grasped > 0, "the expert never grasped, so the check compared nothing"
