"""Meta-World MT10 as one env (pfrl_gym/MetaWorld-MT10-v3): starts, instructions, experts, groups, evaluation."""

from __future__ import annotations

import warnings

import gymnasium as gym
import numpy as np
import pytest

pytest.importorskip("metaworld")

from pfrl_gym.algos.groups import make_group_vec_env  # noqa: E402
from pfrl_gym.data.demos import collect_demos, dataset_summary, load_demos  # noqa: E402
from pfrl_gym.envs import make_expert  # noqa: E402
from pfrl_gym.envs.metaworld import (  # noqa: E402
    METAWORLD_INSTRUCTIONS,
    METAWORLD_TASKS,
    MT10_TASKS,
    NUM_VARIATIONS,
    MetaWorldEnv,
    register_metaworld_envs,
    task_variations,
)
from pfrl_gym.envs.metaworld_multitask import MetaWorldMultiTaskEnv  # noqa: E402
from pfrl_gym.wrappers import InstructionWrapper  # noqa: E402
from pfrl_gym.wrappers.instruction import tokenize_instruction  # noqa: E402
from pfrl_gym.zoo.evaluation import (  # noqa: E402
    evaluate,
    load_evaluations,
    read_success_curve,
    task_success_rates,
)

MT10_ID = "pfrl_gym/MetaWorld-MT10-v3"


@pytest.fixture(scope="module", autouse=True)
def _registered() -> None:
    register_metaworld_envs()


@pytest.fixture(scope="module")
def mt10() -> MetaWorldMultiTaskEnv:
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(MT10_ID)
    yield env
    env.close()


def test_registered_ids_hold_the_benchmarks_tasks(mt10):
    assert mt10.unwrapped.tasks == MT10_TASKS
    assert task_variations(mt10) == 10 * NUM_VARIATIONS
    assert mt10.spec.max_episode_steps == 500
    assert gym.spec("pfrl_gym/MetaWorld-MT50-v3").kwargs["tasks"] == METAWORLD_TASKS


@pytest.mark.parametrize("start", [0, 7, 13, 499])
def test_start_k_is_variation_k_div_n_of_task_k_mod_n(mt10, start):
    observation, info = mt10.reset(seed=start)
    task, variation = MT10_TASKS[start % 10], start // 10
    assert (info["task"], info["variation"], info["task_idx"]) == (task, variation, start)
    base = mt10.unwrapped
    assert base.task_name == task and base.instruction == METAWORLD_INSTRUCTIONS[task]
    single = MetaWorldEnv(task)
    expected, _ = single.reset(options={"task_idx": variation})
    single.close()
    np.testing.assert_array_equal(observation, expected)  # the same start as the single-task env's
    assert mt10.observation_space.contains(observation)
    again, _ = mt10.reset(options={"task_idx": start})
    np.testing.assert_array_equal(again, observation)


def test_seeds_wrap_around_and_step_infos_name_the_task(mt10):
    first, _ = mt10.reset(seed=3)
    wrapped, _ = mt10.reset(seed=503)
    np.testing.assert_array_equal(first, wrapped)
    _, _, _, _, info = mt10.step(np.zeros(4, dtype=np.float32))
    assert info["task"] == "door-open-v3" and info["task_idx"] == 3 and "is_success" in info


def test_sub_envs_are_built_on_first_use():
    env = MetaWorldMultiTaskEnv(MT10_TASKS)
    for iteration in range(3):
        env.reset(seed=2 + 10 * iteration)  # always pick-place
    assert list(env._envs) == ["reach-v3", "pick-place-v3"]  # reach: built at construction for the spaces
    env.close()


def test_instruction_wrapper_follows_the_task():
    env = InstructionWrapper(gym.make(MT10_ID))
    for start in (0, 1, 5):
        observation, _ = env.reset(seed=start)
        expected = tokenize_instruction(METAWORLD_INSTRUCTIONS[MT10_TASKS[start]], env.max_tokens, env.vocab_size)
        np.testing.assert_array_equal(observation["instruction"], expected)
    env.close()


def test_the_expert_switches_policies_with_the_task(mt10):
    expert = make_expert(mt10)
    for start in (0, 3, 5):  # reach, door-open, drawer-close
        observation, info = mt10.reset(seed=start)
        expert.reset(observation, info)
        success, done = False, False
        while not done:
            observation, _, terminated, truncated, info = mt10.step(expert.act(observation))
            success, done = success or info["is_success"], terminated or truncated
        assert success, MT10_TASKS[start]


def test_demos_cycle_through_the_tasks_with_their_instructions(tmp_path):
    path = collect_demos(MT10_ID, 10, noise=0.0, seed=1000, path=tmp_path / "demos")
    trajectories = load_demos(path)
    assert [t.task for t in trajectories] == list(MT10_TASKS)  # seeds 1000..1009: one per task
    assert [t.instruction for t in trajectories] == [METAWORLD_INSTRUCTIONS[task] for task in MT10_TASKS]
    assert all(t.success for t in trajectories)
    summary = dataset_summary(path)
    assert summary["tasks"] == sorted(MT10_TASKS)
    assert summary["task_success"] == {task: (1, 1) for task in MT10_TASKS}


def test_groups_of_one_iteration_cover_every_task_and_keep_their_task():
    groups = make_group_vec_env(MT10_ID, n_groups=10, group_size=2, chunk_size=5, max_episode_steps=10)

    def policy_fn(batch):
        n = len(batch["state"])
        return np.zeros((n, 20), dtype=np.float32), np.zeros(n, dtype=np.float32), None

    for iteration in range(2):
        episodes, stats = groups.collect_episodes(policy_fn, iteration)
        tasks = [episode.task for episode in episodes]
        assert tasks == [task for task in MT10_TASKS for _ in range(2)]
        assert stats.tasks.tolist() == list(MT10_TASKS)
        assert {f"rollout/success_rate/{task}" for task in MT10_TASKS} <= set(stats.as_dict())
        assert [episode.instruction for episode in episodes] == [METAWORLD_INSTRUCTIONS[task] for task in tasks]
    groups.close()


def test_evaluation_splits_success_by_task(mt10, tmp_path):
    class Still:
        def predict(self, observation, deterministic=True):
            return np.zeros(4, dtype=np.float32), None

    short = gym.wrappers.TimeLimit(mt10.unwrapped, max_episode_steps=3)
    result = evaluate(Still(), short, seeds=range(12))
    assert result.tasks.tolist() == [*MT10_TASKS, *MT10_TASKS[:2]]
    rates = result.task_success_rates()
    assert list(rates) == list(MT10_TASKS) and all(rate == 0.0 for rate in rates.values())
    assert result.summary().endswith("; per task: " + ", ".join(f"{task} 0.00" for task in MT10_TASKS))
    assert task_success_rates(np.array(["a", "a", "b"]), np.array([True, False, True])) == {"a": 0.5, "b": 1.0}
    assert task_success_rates(np.array(["a", "a"]), np.array([True, False])) == {}  # one task: nothing to split
    assert task_success_rates(None, np.array([True])) == {}
    history = {"timesteps": np.array([1, 2]), "successes": np.zeros((2, 3)), "tasks": result.tasks[:3]}
    np.savez(tmp_path / "evaluations.npz", **history)
    history = load_evaluations(tmp_path, up_to=1)
    assert history["timesteps"].tolist() == [1] and history["tasks"].tolist() == list(MT10_TASKS[:3])
    last = np.array([[False, False, False], [True, True, False]])
    np.savez(tmp_path / "evaluations.npz", timesteps=np.array([5, 9]), successes=last, tasks=result.tasks[:3])
    curve = read_success_curve(tmp_path)
    assert curve.steps == [5, 9] and curve.success == [0.0, pytest.approx(2 / 3)] and curve.episodes == 3
    assert curve.task_success == dict(zip(MT10_TASKS[:3], [1.0, 1.0, 0.0], strict=True))
    assert np.isnan(curve.eval_seconds)
    (tmp_path / "evaluations.npz").unlink()
    with pytest.raises(ValueError, match="no evaluation"):
        read_success_curve(tmp_path)


def test_bad_task_lists_and_starts_are_refused():
    with pytest.raises(ValueError, match="non-empty list"):
        MetaWorldMultiTaskEnv(())
    with pytest.raises(ValueError, match="non-empty list"):
        MetaWorldMultiTaskEnv("reach-v3")
    with pytest.raises(ValueError, match="unknown Meta-World task 'reach'"):
        MetaWorldMultiTaskEnv(("reach",))
    with pytest.raises(ValueError, match="must not repeat"):
        MetaWorldMultiTaskEnv(("reach-v3", "reach-v3"))
    env = MetaWorldMultiTaskEnv(("reach-v3", "push-v3"))
    with pytest.raises(ValueError, match=r"\[0, 100\)"):
        env.reset(options={"task_idx": 100})
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.zeros(4))
    env.close()


def test_one_bc_run_on_mt10_logs_success_per_task(tmp_path):
    import csv

    from pfrl_gym.zoo.runs import TrainOptions
    from pfrl_gym.zoo.train import train

    options = TrainOptions(
        algo="bc",
        env_id=MT10_ID,
        n_timesteps=5,
        log_folder=str(tmp_path / "logs"),
        seed=0,
        eval_freq=5,
        eval_episodes=10,
        demos=10,
        demo_noise=0.0,
        verbose=0,
    )
    result = train(options)
    assert result.last_eval.tasks.tolist() == list(MT10_TASKS)
    history = load_evaluations(result.run.path)
    assert history["tasks"].tolist() == list(MT10_TASKS)
    with (result.run.path / "progress.csv").open() as file:
        row = list(csv.DictReader(file))[-1]
    for task in MT10_TASKS:
        assert float(row[f"eval/success_rate/{task}"]) in (0.0, 1.0)  # one episode per task


def test_relative_positions_reach_every_task():
    env = gym.make("pfrl_gym/MetaWorld-MT10-v3", relative_positions=True)
    for start in range(3):
        obs, _ = env.reset(seed=start)
        assert obs.shape == (48,) and env.observation_space.contains(obs)
        np.testing.assert_allclose(obs[39:42], obs[36:39] - obs[0:3], atol=1e-6)
    env.close()


def test_start_tasks_narrow_the_resets_and_keep_the_spaces(mt10):
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        env = gym.make(MT10_ID, start_tasks=["door-open-v3"])
    try:
        assert env.observation_space == mt10.observation_space and env.action_space == mt10.action_space
        assert task_variations(env) == NUM_VARIATIONS
        for start in (0, 1, 49):
            _, info = env.reset(seed=start)
            assert (info["task"], info["variation"]) == ("door-open-v3", start)
            assert env.unwrapped.instruction == METAWORLD_INSTRUCTIONS["door-open-v3"]
    finally:
        env.close()
    for bad, message in ((["door-open"], "not among"), ([], "non-empty"), (["door-open-v3"] * 2, "repeat")):
        with pytest.raises(ValueError, match=message):
            MetaWorldMultiTaskEnv(tasks=MT10_TASKS, start_tasks=bad)
