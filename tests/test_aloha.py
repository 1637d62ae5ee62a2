"""ALOHA bimanual tasks: env API, reproducible resets, reward stages, scripted experts, registration."""

from __future__ import annotations

import importlib.util
import subprocess
import sys

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env

pytest.importorskip("mujoco")
if importlib.util.find_spec("gym_aloha") is None:
    pytest.skip("the ALOHA models need `pip install --no-deps gym-aloha`", allow_module_level=True)

from pfrl_gym.data.demos import collect_demos, load_demos  # noqa: E402
from pfrl_gym.envs import make_expert  # noqa: E402
from pfrl_gym.envs.aloha import (  # noqa: E402
    ALOHA_HORIZON,
    ALOHA_INSERTION_ID,
    ALOHA_TRANSFER_CUBE_ID,
    register_aloha_envs,
    tasks,
)
from pfrl_gym.envs.aloha.experts import InsertionExpert, TransferCubeExpert  # noqa: E402

register_aloha_envs()
ENV_IDS = [ALOHA_TRANSFER_CUBE_ID, ALOHA_INSERTION_ID]
EXPERTS = {ALOHA_TRANSFER_CUBE_ID: TransferCubeExpert, ALOHA_INSERTION_ID: InsertionExpert}


def run_expert(env: gym.Env, seed: int, noise: float = 0.0) -> tuple[list[int], dict, bool, int]:
    """One expert episode: the stage after every step, the last info, whether it terminated, its length."""
    expert = make_expert(env, noise=noise, seed=seed)
    obs, info = env.reset(seed=seed)
    expert.reset(obs, info)
    stages = []
    while True:
        obs, reward, terminated, truncated, info = env.step(expert.act(obs))
        stages.append(info["stage"])
        assert reward == info["stage"] / 4
        if terminated or truncated:
            return stages, info, terminated, len(stages)


@pytest.mark.filterwarnings("ignore:.*observation space m.* value is .*infinity")  # velocities are unbounded
@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_and_spaces(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=0)
    assert obs.dtype == np.float32 and obs.shape == env.observation_space.shape
    assert env.action_space.shape == (14,)
    assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
    assert info == {"is_success": False, "stage": 0}
    assert env.spec.max_episode_steps == ALOHA_HORIZON
    base = env.unwrapped
    assert isinstance(base.instruction, str) and base.instruction
    assert base.task_name in {"aloha-transfer-cube", "aloha-insertion"}
    # The named slices tile the observation exactly, in order.
    bounds = sorted((part.start, part.stop) for part in base.obs_slices.values())
    assert bounds[0][0] == 0 and bounds[-1][1] == obs.shape[0]
    assert all(stop == start for (_, stop), (start, _) in zip(bounds[:-1], bounds[1:], strict=True))


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_seeded_resets_and_rollouts_are_reproducible(env_id):
    env = gym.make(env_id)
    actions = np.random.default_rng(0).uniform(-1, 1, size=(15, 14)).astype(np.float32)

    def rollout(seed: int) -> np.ndarray:
        observations = [env.reset(seed=seed)[0]]
        observations += [env.step(action)[0] for action in actions]
        return np.stack(observations)

    first, again, other = rollout(3), rollout(3), rollout(4)
    np.testing.assert_array_equal(first, again)
    object_pos = env.unwrapped.obs_slices[f"{env.unwrapped.objects[0]}_pos"]
    assert not np.allclose(first[0, object_pos], other[0, object_pos])


def test_resets_cover_act_object_ranges():
    env = gym.make(ALOHA_INSERTION_ID).unwrapped
    slices = env.obs_slices
    peg, socket = [], []
    for seed in range(20):
        obs, _ = env.reset(seed=seed)
        peg.append(obs[slices["red_peg_joint_pos"]])
        socket.append(obs[slices["blue_socket_joint_pos"]])
    peg, socket = np.array(peg), np.array(socket)
    assert np.all((peg[:, 0] >= 0.1) & (peg[:, 0] <= 0.2)) and np.all((socket[:, 0] >= -0.2) & (socket[:, 0] <= -0.1))
    assert np.all((peg[:, 1] >= 0.4) & (peg[:, 1] <= 0.6)) and np.ptp(peg[:, 1]) > 0.1


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_stage_rises_through_an_expert_episode(env_id):
    env = gym.make(env_id)
    stages, info, terminated, length = run_expert(env, seed=1)
    assert terminated and info["is_success"] and stages[-1] == 4
    assert length < ALOHA_HORIZON
    # Nothing at first, a touch on the table (1), then a carry that stays lifted (>= 2) up to success (4).
    success_at = stages.index(4)
    lifted = np.array(stages[:success_at]) >= 2
    carry_start = success_at - int(np.argmin(lifted[::-1])) if not lifted.all() else 0
    assert stages[0] == 0 and 1 in stages[:carry_start]
    assert success_at - carry_start >= 20  # lifted for at least 0.4 s without a drop


def test_expert_keeps_holding_without_termination():
    env = gym.make(ALOHA_TRANSFER_CUBE_ID, terminate_on_success=False)
    stages, info, terminated, length = run_expert(env, seed=2)
    assert not terminated and length == ALOHA_HORIZON
    assert max(stages) == 4 and info["is_success"]  # the left arm still holds the cube at the end


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_random_policy_does_not_succeed(env_id):
    env = gym.make(env_id)
    env.action_space.seed(0)
    successes, best_stage = 0, 0
    for seed in range(2):
        env.reset(seed=seed)
        truncated = terminated = False
        while not (terminated or truncated):
            obs, _, terminated, truncated, info = env.step(env.action_space.sample())
            best_stage = max(best_stage, info["stage"])
            assert env.observation_space.contains(obs)
        successes += info["is_success"]
    assert successes == 0 and best_stage < 3


def test_actions_move_the_ee_targets_and_grippers():
    env = tasks.AlohaTransferCubeEnv()
    obs, _ = env.reset(seed=0)
    s = env.obs_slices
    action = np.zeros(14, dtype=np.float32)
    action[0] = 1.0  # left +x
    action[6] = 1.0  # left gripper open
    action[13] = -1.0  # right gripper closed
    for _ in range(10):
        new_obs, *_ = env.step(action)
    np.testing.assert_allclose(
        new_obs[s["left_ee_pos"]][0] - obs[s["left_ee_pos"]][0], 10 * env.translation_scale, atol=1e-6
    )
    np.testing.assert_allclose(new_obs[s["right_ee_pos"]], obs[s["right_ee_pos"]], atol=1e-6)
    assert obs[s["left_qpos"]][6] < 0.1 and new_obs[s["left_qpos"]][6] > 0.6 and new_obs[s["right_qpos"]][6] < 0.1
    # The arm follows its target through the weld (the EE target sits between the fingers).
    np.testing.assert_allclose(env.data.mocap_pos[env._mocap_id[0]], new_obs[s["left_ee_pos"]], atol=1e-6)
    rotation = np.zeros(14, dtype=np.float32)
    rotation[4] = 1.0  # left pitch
    before = env.step(np.zeros(14, dtype=np.float32))[0][s["left_ee_quat"]]
    after = env.step(rotation)[0][s["left_ee_quat"]]
    angle = 2 * np.arccos(np.clip(abs(float(np.dot(before, after))), 0.0, 1.0))
    np.testing.assert_allclose(angle, env.rotation_scale, rtol=1e-3)


def test_expert_is_registered_and_collect_demos_works(tmp_path):
    env = gym.make(ALOHA_TRANSFER_CUBE_ID)
    expert = make_expert(env, noise=0.1, seed=0)
    assert isinstance(expert.expert, TransferCubeExpert)
    assert isinstance(make_expert(gym.make(ALOHA_INSERTION_ID)).expert, InsertionExpert)
    path = collect_demos(ALOHA_TRANSFER_CUBE_ID, 1, noise=0.0, seed=5, path=tmp_path / "cube")
    (trajectory,) = load_demos(path)
    assert trajectory.success and trajectory.task == "aloha-transfer-cube"
    assert trajectory.instruction == env.unwrapped.instruction
    assert trajectory.observations.shape[1] == env.observation_space.shape[0]


def test_bad_arguments_raise_clear_errors(monkeypatch):
    env = tasks.AlohaTransferCubeEnv()
    env.reset(seed=0)
    with pytest.raises(ValueError, match="shape"):
        env.step(np.zeros(7, dtype=np.float32))
    with pytest.raises(ValueError, match="translation_scale"):
        tasks.AlohaInsertionEnv(translation_scale=0.0)
    with pytest.raises(ValueError, match="render_mode"):
        tasks.AlohaInsertionEnv(render_mode="human")
    with pytest.raises(ValueError, match="camera"):
        tasks.AlohaInsertionEnv(camera="nope")
    with pytest.raises(ValueError, match="ALOHA env"):
        TransferCubeExpert(gym.make("pfrl_gym/PointReach-v0"))
    with pytest.raises(ValueError, match="reset"):
        TransferCubeExpert(env).act(np.zeros(env.observation_space.shape, dtype=np.float32))
    monkeypatch.setattr(tasks.importlib.util, "find_spec", lambda name: None)
    with pytest.raises(ModuleNotFoundError, match="pip install --no-deps gym-aloha"):
        tasks.AlohaTransferCubeEnv()


def test_registration_imports_neither_mujoco_models_nor_gym_aloha():
    code = (
        "import sys; from pfrl_gym.envs.aloha import register_aloha_envs; register_aloha_envs(); "
        "import gymnasium as gym; assert 'pfrl_gym/AlohaInsertion-v0' in gym.registry; "
        "print(any(m in sys.modules for m in ('pfrl_gym.envs.aloha.tasks', 'gym_aloha', 'dm_control')))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


@pytest.mark.filterwarnings("ignore::pytest.PytestUnraisableExceptionWarning")  # a failed Renderer's __del__
@pytest.mark.filterwarnings("ignore::UserWarning")  # GLFW's "no DISPLAY" warnings
def test_render_rgb_array():
    env = tasks.AlohaTransferCubeEnv(render_mode="rgb_array", width=64, height=48)
    env.reset(seed=0)
    try:
        frame = env.render()
    except RuntimeError as error:
        pytest.skip(f"no OpenGL context on this machine: {error}")
    finally:
        env.close()
    assert frame.shape == (48, 64, 3) and frame.dtype == np.uint8 and frame.std() > 0
