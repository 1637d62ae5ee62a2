"""Group rollouts in worker processes: the same episodes as in-process, clear errors, no orphans."""

from __future__ import annotations

import multiprocessing
import os
import signal
import time

import numpy as np
import pytest

import pfrl_gym  # noqa: F401  (registers env ids)
from pfrl_gym.algos import rollout_workers
from pfrl_gym.algos.groups import make_group_vec_env
from pfrl_gym.algos.rollout_workers import (
    RolloutWorkerError,
    WorkerGroupRolloutEnv,
    resolve_n_workers,
    split_evenly,
    worker_cpus,
)

POINT_REACH = "pfrl_gym/PointReach-v0"


def seeded_policy(seed: int):
    """A policy_fn whose actions depend on the observations and on one RNG consumed call by call."""
    rng = np.random.default_rng(seed)
    weights = rng.normal(size=(2, 4))

    def policy_fn(batch):
        flat = np.concatenate([np.asarray(v, dtype=np.float64).reshape(len(v), -1) for v in batch.values()], axis=1)
        mean = np.tanh(flat[:, :2] @ weights)
        actions = mean + 0.3 * rng.normal(size=mean.shape)
        return actions.astype(np.float32), rng.normal(size=len(actions)).astype(np.float32), flat[:, :3]

    return policy_fn


class _StopEarly:
    """Ends member ``j`` at decision step ``1 + j % 3`` (an EpisodeStopper)."""

    def begin(self, tasks):
        self.steps = np.zeros(len(tasks), dtype=int)

    def __call__(self, index, features, observations):
        stop = self.steps[index] >= 1 + index % 3
        self.steps[index] += 1
        return stop


def rollouts(n_workers: int, iterations: int = 2, stopper=None):
    env = make_group_vec_env(POINT_REACH, n_groups=3, group_size=3, chunk_size=2, seed=5, n_workers=n_workers)
    try:
        policy_fn = seeded_policy(0)
        return [env.collect_episodes(policy_fn, i, stopper=stopper) for i in range(iterations)]
    finally:
        env.close()


def test_split_evenly_covers_every_env_once():
    parts = split_evenly(10, 3)
    assert [len(p) for p in parts] == [3, 4, 3] and [i for p in parts for i in p] == list(range(10))


@pytest.mark.skipif(not hasattr(os, "sched_getaffinity"), reason="CPU pinning is Linux-only")
def test_workers_are_pinned_one_per_cpu_when_the_run_has_as_many_cpus():
    cpus = sorted(os.sched_getaffinity(0))
    assert worker_cpus(len(cpus) + 1) == [None] * (len(cpus) + 1)  # more workers than CPUs: not pinned
    if len(cpus) > 1:
        assert worker_cpus(len(cpus) - 1) == [None] * (len(cpus) - 1)  # spare CPUs (other runs'): not pinned
    if not 2 <= len(cpus) <= 8:
        pytest.skip("pins as many workers as CPUs: needs 2 to 8 of them here")
    env = make_group_vec_env(POINT_REACH, n_groups=len(cpus), group_size=1, seed=0, n_workers=len(cpus))
    try:
        assert env.cpus == cpus
        assert [os.sched_getaffinity(p.pid) for p in env._processes] == [{cpu} for cpu in cpus]
        assert os.sched_getaffinity(0) == set(cpus)  # the learner itself stays free
    finally:
        env.close()


@pytest.mark.parametrize("n_workers, stopper", [(2, None), (4, None), (2, _StopEarly())])
def test_workers_give_bit_identical_episodes(n_workers, stopper):
    local, remote = rollouts(1, stopper=stopper), rollouts(n_workers, stopper=stopper)
    for (episodes_a, stats_a), (episodes_b, stats_b) in zip(local, remote, strict=True):
        if stopper is not None:
            assert stats_a.stopped.any() and np.array_equal(stats_a.stopped, stats_b.stopped)
        assert np.array_equal(stats_a.successes, stats_b.successes)
        assert np.array_equal(stats_a.episode_lengths, stats_b.episode_lengths)
        for a, b in zip(episodes_a, episodes_b, strict=True):
            assert np.array_equal(a.observations, b.observations) and np.array_equal(a.actions, b.actions)
            assert np.array_equal(a.features, b.features) and a.episode_return == b.episode_return
            assert (a.task, a.instruction, a.seed, a.group) == (b.task, b.instruction, b.seed, b.group)


def test_a_worker_that_raises_is_named_with_its_traceback():
    with pytest.raises(RolloutWorkerError, match=r"rollout worker \d+ .*raised:[\s\S]*no_such_argument"):
        make_group_vec_env(POINT_REACH, 2, 2, env_kwargs={"no_such_argument": 1}, n_workers=2)
    assert not multiprocessing.active_children()


def test_a_killed_worker_ends_the_rollout_with_a_clear_error_and_no_orphans():
    env = make_group_vec_env(POINT_REACH, 2, 2, chunk_size=2, n_workers=2)
    assert isinstance(env, WorkerGroupRolloutEnv)
    victim = env._processes[1]
    os.kill(victim.pid, signal.SIGKILL)
    victim.join(timeout=5)
    with pytest.raises(RolloutWorkerError, match=r"rollout worker 1 .*(died|closed its pipe)"):
        env.collect_episodes(seeded_policy(0), 0)
    deadline = time.time() + 10
    while multiprocessing.active_children() and time.time() < deadline:
        time.sleep(0.1)
    assert not multiprocessing.active_children()
    env.close()  # closing again is harmless


def test_auto_workers_take_one_per_usable_cpu_and_at_most_one_per_env(monkeypatch):
    monkeypatch.setattr(rollout_workers, "usable_cpus", lambda: 4)
    assert resolve_n_workers("auto", 32) == 4
    assert resolve_n_workers("auto", 3) == 3  # no worker without an env
    assert resolve_n_workers(2, 32) == 2
    monkeypatch.setattr(rollout_workers, "usable_cpus", lambda: 1)
    assert resolve_n_workers("auto", 32) == 1
    for bad in (0, "two", 1.5, True):
        with pytest.raises(ValueError, match="n_workers must be a positive int"):
            resolve_n_workers(bad, 8)


def test_a_base_wrapper_in_the_workers_records_what_it_records_in_process():
    from pfrl_gym.algos.pf_awr import StepRecorder

    records = []
    for n_workers in (1, 2):
        env = make_group_vec_env(
            POINT_REACH, 2, 2, chunk_size=2, seed=5, base_wrapper=StepRecorder, n_workers=n_workers
        )
        try:
            assert isinstance(env, WorkerGroupRolloutEnv) == (n_workers > 1)
            episodes, _ = env.collect_episodes(seeded_policy(0), 0)
            records.append(env.call_member_wrappers(StepRecorder, "recorded"))
        finally:
            env.close()
        for (observations, actions), episode in zip(records[-1], episodes, strict=True):
            assert len(actions) == episode.env_steps and len(observations) == episode.env_steps + 1
    for (obs_a, act_a), (obs_b, act_b) in zip(*records, strict=True):
        assert np.array_equal(obs_a, obs_b) and np.array_equal(act_a, act_b)
    with pytest.raises(ValueError, match="has no StepRecorder layer"):
        make_group_vec_env(POINT_REACH, 1, 2).call_member_wrappers(StepRecorder, "recorded")


def test_pf_grpo_with_workers_learns_the_same_iteration():
    from pfrl_gym.algos.pf_grpo import PFGRPO

    def one_iteration(n_workers):
        model = PFGRPO(
            "ChunkedPolicy",
            POINT_REACH,
            n_groups=2,
            group_size=2,
            chunk_size=2,
            seed=3,
            n_workers=n_workers,
            field_warmup_updates=2,
            pf_updates_per_iteration=2,
            batch_size=64,
        )
        model.learn(1)
        model.group_env.close()
        return {k: v.detach().clone() for k, v in model.policy.state_dict().items()}

    local, remote = one_iteration(1), one_iteration(2)
    assert local.keys() == remote.keys()
    assert all(np.array_equal(local[k].numpy(), remote[k].numpy()) for k in local)


class _SlowController:
    """A ``predict`` that moves the point toward its goal at a speed fixed by its state: episodes of
    different lengths and outcomes, the same whether asked for one observation or a batch."""

    def predict(self, observation, deterministic=True):
        state = np.asarray(observation["state"], dtype=np.float32)
        rows = state.reshape(-1, 4)
        speed = 0.01 + 0.1 * np.abs(np.sin(7.0 * rows[:, 2:3]))
        step = np.clip(speed * (rows[:, 2:4] - rows[:, :2]) / 0.1, -1.0, 1.0)
        chunk = np.tile(step, 2)
        return (chunk[0] if state.ndim == 1 else chunk), None


def test_evaluation_on_the_rollout_workers_gives_the_single_env_episodes(tmp_path):
    from stable_baselines3.common.logger import configure

    from pfrl_gym.algos.pf_grpo import PFGRPO
    from pfrl_gym.zoo.envs import EnvSetup
    from pfrl_gym.zoo.evaluation import SuccessEvalCallback, evaluate, evaluate_on_group_env

    group_env = make_group_vec_env(POINT_REACH, 2, 2, chunk_size=2, n_workers=2)
    single_env = EnvSetup(POINT_REACH, chunk_size=2).make()
    seeds = [11, 3, 7, 20, 5, 9, 14]  # 7 seeds on 4 member envs: a full batch and a partial one
    try:
        one_by_one = evaluate(_SlowController(), single_env, seeds)
        batched = evaluate_on_group_env(_SlowController(), group_env, seeds)
        assert batched.seeds.tolist() == seeds and batched.tasks.tolist() == one_by_one.tasks.tolist()
        assert np.array_equal(batched.successes, one_by_one.successes)
        assert np.array_equal(batched.lengths, one_by_one.lengths)
        np.testing.assert_allclose(batched.returns, one_by_one.returns)
        assert 0 < batched.successes.sum() < len(seeds) and len(set(batched.lengths)) > 2  # a test that can fail
    finally:
        group_env.close()

    model = PFGRPO("ChunkedPolicy", POINT_REACH, n_groups=2, group_size=2, chunk_size=2, seed=0, n_workers=2)
    model.set_logger(configure(None, []))
    try:
        callback = SuccessEvalCallback(single_env, seeds, 10, tmp_path, verbose=0, on_rollout_workers=True)
        callback.init_callback(model)
        assert callback._rollout_workers() is model.group_env
        result = callback.evaluate_now()  # the model's own workers, one batched forward per step
        assert len(result.successes) == len(seeds) and (tmp_path / "evaluations.npz").is_file()
        in_process = SuccessEvalCallback(single_env, seeds, 10, tmp_path, verbose=0)
        in_process.init_callback(model)
        assert in_process._rollout_workers() is None
    finally:
        model.group_env.close()
        single_env.close()
