"""Online PF-AWR (collect, score with A_prog, retrain by eq. offline_awbc): data, weights, improvement, persistence."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest
import torch
from conftest import Recorder, rollout_expert
from stable_baselines3.common.logger import Logger
from test_pf_awr import POINT_REACH, H, deterministic_success

from pfrl_gym.algos.pf_awr import PFAWR, ExpertTakeover, PFAWROnline
from pfrl_gym.algos.pf_awr.intervention import stall_step
from pfrl_gym.wrappers.action_chunk import ActionChunkWrapper

# the rise test was measured with these sizes (test_pf_awr.py's are smaller)
SMALL = dict(batch_size=64, policy_kwargs=dict(trunk="mlp", mlp_hidden=(64, 64)), field_kwargs=dict(hidden_dim=64))


def clean_demos(n: int) -> list:
    env = gym.make(POINT_REACH)
    return [rollout_expert(env, 0.0, seed=1000 + i) for i in range(n)]


def online(dataset=None, **kwargs) -> PFAWROnline:
    settings = dict(
        chunk_size=H, instruction=False, episodes_per_iteration=4, gradient_steps_per_iteration=5, seed=0, **SMALL
    )
    settings.update(kwargs)
    return PFAWROnline("ChunkedPolicy", POINT_REACH, dataset, **settings)


@pytest.fixture(scope="module")
def weak_bc(tmp_path_factory) -> Path:
    """BC on 10 clean demos for 150 steps: deterministic success about 0.1 on held-out starts."""
    bc = PFAWR(
        "ChunkedPolicy", ActionChunkWrapper(gym.make(POINT_REACH), H), clean_demos(10), beta=None, seed=0, **SMALL
    )
    path = tmp_path_factory.mktemp("bc") / "bc.zip"
    bc.learn(150, log_interval=0).save(path)
    return path


def test_dataset_grows_by_the_collected_step_level_episodes():
    demos = clean_demos(3)
    model = online(demos, episodes_per_iteration=4, group_size=2)
    buffer = model.progress_field.buffer
    steps_before = buffer.num_steps
    rollouts, corrections, metrics = model.collect_rollouts()

    assert len(rollouts) == 4 and corrections == []
    assert len(buffer) == 3 + 4 and model.dataset_counts() == {"demo": 3, "rollout": 4, "intervention": 0}
    # step-level: one stored row per env step plus the terminal, with the executed env actions
    assert buffer.num_steps - steps_before == sum(t.num_steps + 1 for t in rollouts)
    assert metrics["rollout/total_env_steps"] == sum(t.num_steps for t in rollouts)
    stored = buffer.trajectories()[-4:]
    for (observations, success, task), rollout in zip(stored, rollouts, strict=True):
        np.testing.assert_array_equal(observations, rollout.observations)
        assert success == rollout.success and task == "point-reach"
    assert rollouts[0].info["seed"] == rollouts[1].info["seed"] != rollouts[2].info["seed"]  # groups of 2
    assert buffer.chunk_size == H and rollouts[0].actions.shape[1] == 2

    model.learn(1, log_interval=0, reset_num_timesteps=False)  # one more iteration
    assert len(buffer) == 3 + 8 and model.iteration == 1
    assert model.num_timesteps == sum(len(o) - 1 for o, _, _ in buffer.trajectories()[-4:])


def test_rollouts_in_worker_processes_enter_the_dataset_as_in_process():
    rollouts = []
    for n_workers in (1, 2):
        model = online(clean_demos(3), episodes_per_iteration=4, group_size=2, n_workers=n_workers)
        try:
            rollouts.append(model.collect_rollouts()[0])
        finally:
            model.group_env.close()
    for a, b in zip(*rollouts, strict=True):
        np.testing.assert_array_equal(a.observations, b.observations)
        np.testing.assert_array_equal(a.actions, b.actions)
        assert (a.success, a.task, a.info["seed"]) == (b.success, b.task, b.info["seed"])


def test_failed_rollouts_are_weighted_towards_the_task_prototype():
    model = online(clean_demos(6), imitate_failures=True, episodes_per_iteration=8, gradient_steps_per_iteration=20)
    model.learn(1, log_interval=0)
    field = model.progress_field
    assert field.prototype_ready("point-reach")
    assert model.dataset_counts()["rollout"] == 8 and not all(ok for _, ok, _ in field.buffer.trajectories())

    batch = field.sample(512)
    failed = ~batch.success
    assert failed.any()
    weights, imitated, _ = model.imitation_weights(batch)
    assert imitated.all()  # imitate_failures: every sample, failures included
    with torch.no_grad():
        rows = np.concatenate([batch.t, batch.t_next, batch.g])
        z_t, z_next, z_goal = field.target_head.embed(
            model.encoder(torch.as_tensor(field.buffer.observations[rows]))
        ).split(len(batch.t))
        prototype = field.prototypes.get(field.task_index("point-reach"))
        to_prototype = -1.0 + field.target_head.score(z_next, prototype) - field.target_head.score(z_t, prototype)
        to_own_terminal = -1.0 + field.target_head.score(z_next, z_goal) - field.target_head.score(z_t, z_goal)
    expected = torch.exp(to_prototype / model.beta).clamp(max=model.weight_max)
    torch.testing.assert_close(weights[failed], expected[failed])
    assert not torch.allclose(weights[failed], torch.exp(to_own_terminal / model.beta).clamp(max=20.0)[failed])


def test_failed_rollouts_are_not_imitated_by_default():
    model = online(clean_demos(4))
    model.learn(1, log_interval=0)
    batch = model.progress_field.sample(256)
    weights, imitated, _ = model.imitation_weights(batch)
    assert (~batch.success).any()
    assert not imitated[~batch.success].any() and (weights[~batch.success] == 0).all()


def test_success_rises_from_a_weak_bc_policy(weak_bc):
    """Seeded PointReach: 24 iterations of 8 sampled rollouts and 100 steps (about 7k env steps)."""
    before = deterministic_success(PFAWR.load(weak_bc, device="cpu"))
    model = PFAWROnline.from_pretrained(
        weak_bc, POINT_REACH, instruction=False, seed=0, gradient_steps_per_iteration=100, batch_size=64
    )
    model.learn(7000, log_interval=0)
    after = deterministic_success(model)
    # measured: 0.11 -> 0.85 after 24 iterations (seeds 1, 2 of the same protocol: 0.07 -> 0.72, 0.08 -> 0.92)
    assert before < 0.2 and after > before + 0.4, (before, after)


def test_logs_pf_awr_metrics_rollouts_and_dataset():
    model = online(clean_demos(4))
    recorder = Recorder()
    model.set_logger(Logger(None, [recorder]))
    model.learn(1, log_interval=1)
    row = recorder.rows[-1]
    for key in (
        "progress/td_loss",
        "progress/advantage_mean",
        "train/weight_mean",
        "train/imitated_fraction",
        "train/imitation_loss",
        "rollout/success_rate",
        "rollout/total_env_steps",
        "dataset/episodes",
        "dataset/steps",
        "dataset/rollout_episodes",
        "dataset/intervention_episodes",
        "time/rollout_s",
        "time/update_s",
    ):
        assert key in row and np.isfinite(row[key]), key
    assert row["dataset/episodes"] == 8 and row["dataset/rollout_episodes"] == 4
    assert row["time/rollout_s"] > 0 and row["time/update_s"] > 0


def test_expert_takeover_adds_marked_corrections(weak_bc):
    model = PFAWROnline.from_pretrained(
        weak_bc, POINT_REACH, instruction=False, seed=0, episodes_per_iteration=4, intervention=ExpertTakeover()
    )
    rollouts, corrections, metrics = model.collect_rollouts()
    failures = {t.info["seed"]: t for t in rollouts if not t.success}
    stalls = {
        seed: stall_step(v) for seed, v in zip(failures, model.progress_values(list(failures.values())), strict=True)
    }
    # a failure still progressing at its time limit leaves the expert no step: it gets no correction
    correctable = [seed for seed, k in stalls.items() if k < failures[seed].num_steps]
    assert correctable and [c.info["seed"] for c in corrections] == correctable
    assert model.dataset_counts() == {"demo": 10, "rollout": 4, "intervention": len(corrections)}
    assert metrics["rollout/intervention_success_rate"] == 1.0  # the noiseless expert finishes from anywhere
    for correction in corrections:
        failure, k = failures[correction.info["seed"]], correction.info["takeover_step"]
        assert correction.info["source"] == "intervention" and correction.success
        assert k == stalls[correction.info["seed"]]  # where the field saw no more progress
        np.testing.assert_allclose(correction.observations[: k + 1], failure.observations[: k + 1], atol=1e-6)
        np.testing.assert_array_equal(correction.actions[:k], failure.actions[:k])
    assert metrics["rollout/intervention_env_steps"] == sum(c.num_steps - c.info["takeover_step"] for c in corrections)


def test_save_load_continues_with_sources_and_field(tmp_path):
    model = online(clean_demos(3))
    model.learn(1, log_interval=0)
    model.save(tmp_path / "online.zip")
    loaded = PFAWROnline.load(tmp_path / "online.zip", device="cpu")
    assert loaded.dataset_counts() == model.dataset_counts() == {"demo": 3, "rollout": 4, "intervention": 0}
    assert loaded.num_timesteps == model.num_timesteps and loaded.iteration == 1
    assert len(loaded.progress_field.buffer) == 7 and loaded.chunk_size == H
    observation = loaded.observation_space.sample()
    np.testing.assert_array_equal(
        model.predict(observation, deterministic=True)[0], loaded.predict(observation, deterministic=True)[0]
    )
    loaded.learn(1, log_interval=0, reset_num_timesteps=False)
    assert loaded.iteration == 2 and len(loaded.progress_field.buffer) == 11


def test_bad_arguments_name_the_fix(weak_bc):
    with pytest.raises(ValueError, match="multiple of group_size"):
        online(clean_demos(2), episodes_per_iteration=3, group_size=2)
    model = online(clean_demos(2))
    with pytest.raises(ValueError, match="source must be one of"):
        model.add_episodes(clean_demos(1), source="human")
    without_actions = clean_demos(1)[0]
    without_actions.actions = None
    with pytest.raises(ValueError, match="per-step env actions"):
        model.add_episodes([without_actions])
    with pytest.raises(ValueError, match="chunk_size"):
        PFAWROnline.from_pretrained(weak_bc, POINT_REACH, instruction=False, chunk_size=3)


def test_zoo_trains_pf_awr_online_from_a_bc_run(tmp_path):
    def zoo(*args: str) -> None:
        env = {**os.environ, "OMP_NUM_THREADS": "1", "PFRL_ZOO_TRACEBACK": "1"}
        result = subprocess.run(
            [sys.executable, "-m", "pfrl_gym.zoo.cli", "train", "--env", POINT_REACH, "--seed", "0", *args],
            cwd=tmp_path,
            env=env,
            capture_output=True,
            text=True,
            timeout=300,
        )
        assert result.returncode == 0, result.stdout + result.stderr

    small = ["batch_size:64", "field_kwargs:dict(hidden_dim=64)"]
    zoo(
        "--algo",
        "bc",
        "-n",
        "10",
        "--demos",
        "4",
        "--eval-freq",
        "0",
        "-params",
        *small,
        "policy_kwargs:dict(trunk='mlp',mlp_hidden=[64,64])",
    )
    bc_run = tmp_path / "logs" / "bc" / "pfrl_gym-PointReach-v0_1"
    zoo(
        "--algo",
        "pf_awr_online",
        "-n",
        "50",
        "--pretrained",
        str(bc_run),
        "--eval-freq",
        "50",
        "--eval-episodes",
        "2",
        "-params",
        *small,
        "episodes_per_iteration:2",
        "gradient_steps_per_iteration:3",
    )
    run = tmp_path / "logs" / "pf_awr_online" / "pfrl_gym-PointReach-v0_1"
    model = PFAWROnline.load(run / "pfrl_gym-PointReach-v0.zip", device="cpu")
    assert model.num_timesteps >= 50 and model.beta == 1.5 and model.chunk_size == 5
    assert model.dataset_counts()["demo"] == 4 and model.dataset_counts()["rollout"] >= 2
    assert len(np.load(run / "evaluations.npz")["timesteps"]) >= 1
