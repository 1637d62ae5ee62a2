"""The start curriculum of PF-GRPO's groups: learnability weights, distinct draws, persistence."""

from __future__ import annotations

import numpy as np
import pytest
from stable_baselines3.common.logger import Logger
from test_pf_grpo import POINT_REACH, QUICK, weak_bc  # noqa: F401  (the fixture)

from pfrl_gym.algos.groups import make_group_vec_env
from pfrl_gym.algos.pf_grpo import PFGRPO
from pfrl_gym.algos.start_curriculum import StartCurriculum


def test_weights_favour_starts_whose_groups_disagree():
    curriculum = StartCurriculum(pool_size=4, floor=0.02, prior=0.5)
    np.testing.assert_allclose(curriculum.weights("task"), 0.25)  # nothing tried: uniform
    curriculum.observe(["task"] * 3, np.array([10, 11, 12]), base=10, successes=[[1, 1], [0, 0], [1, 0]])
    weights = curriculum.weights("task")
    raw = np.array([0.0, 0.0, 0.25, 0.25]) + 0.02  # all-success, all-fail, mixed, untried (prior 0.5)
    np.testing.assert_allclose(weights, raw / raw.sum())
    assert weights[0] > 0 and weights[1] > 0  # the floor keeps solved and hopeless starts reachable
    np.testing.assert_array_equal(curriculum.visits["task"], [1, 1, 1, 0])
    assert curriculum.summary() == {
        "starts/tried": 0.75,
        "starts/mixed": pytest.approx(1 / 3),
        "starts/all_fail": pytest.approx(1 / 3),
        "starts/all_success": pytest.approx(1 / 3),
    }


def test_draws_are_distinct_per_env_id_reproducible_and_follow_the_weights():
    ids = ["a", "a", "a", "b"]
    first = StartCurriculum(pool_size=5, seed=3).draw(ids, base=100)
    assert len(set(first[:3])) == 3 and all(100 <= s < 105 for s in first)
    np.testing.assert_array_equal(StartCurriculum(pool_size=5, seed=3).draw(ids, base=100), first)
    curriculum = StartCurriculum(pool_size=10, floor=1e-3)
    curriculum.observe(["a"] * 10, np.arange(10), 0, [[1, 0]] + [[0, 0]] * 9)  # only start 0 is mixed
    draws = np.concatenate([curriculum.draw(["a"], base=0) for _ in range(200)])
    assert np.mean(draws == 0) > 0.8  # weight 0.251 against 9 x 0.001


def test_bad_pools_and_outcomes_are_refused():
    with pytest.raises(ValueError, match="pool_size"):
        StartCurriculum(pool_size=0)
    with pytest.raises(ValueError, match="floor"):
        StartCurriculum(pool_size=5, floor=0.0)
    with pytest.raises(ValueError, match="raise start_pool"):
        StartCurriculum(pool_size=2).draw(["a", "a", "a"], base=0)
    with pytest.raises(ValueError, match="outside"):
        StartCurriculum(pool_size=2).observe(["a"], np.array([7]), base=0, successes=[[1, 0]])
    with pytest.raises(ValueError, match="one seed and one row"):
        StartCurriculum(pool_size=2).observe(["a", "a"], np.array([0]), base=0, successes=[[1, 0]])


def test_group_env_resets_from_given_seeds():
    env = make_group_vec_env(POINT_REACH, 2, 2, chunk_size=2, instruction=False)
    env.reset(0, seeds=[5, 9])
    np.testing.assert_array_equal(env.group_seeds, [5, 9])
    given = env.reset(0, seeds=[5, 9])
    np.testing.assert_array_equal(given, env.reset(0, seeds=np.array([5, 9])))
    assert not np.array_equal(given, env.reset(0))  # iteration 0 cycles from seeds 0, 1
    with pytest.raises(ValueError, match="one per group"):
        env.reset(0, seeds=[5])
    env.close()


def test_pf_grpo_draws_starts_from_the_pool_and_keeps_the_curriculum_when_saved(weak_bc, tmp_path):  # noqa: F811
    with pytest.raises(ValueError, match="pass start_pool"):
        PFGRPO.from_pretrained(weak_bc, POINT_REACH, **QUICK, start_sampling="learnability")
    with pytest.raises(ValueError, match="start_sampling"):
        PFGRPO.from_pretrained(weak_bc, POINT_REACH, **QUICK, start_sampling="uniform")
    model = PFGRPO.from_pretrained(
        weak_bc, POINT_REACH, **QUICK, seed=0, lambda_prog=0.0, start_sampling="learnability", start_pool=6
    )
    model.set_logger(Logger(None, []))
    model.learn(600, log_interval=0)
    curriculum = model.start_curriculum
    (env_id,) = curriculum.visits
    assert curriculum.visits[env_id].sum() == 2 * model.iteration  # every group's outcome was recorded
    assert set(model.group_env.group_seeds) <= set(range(6))
    model.save(tmp_path / "grpo.zip")
    loaded = PFGRPO.load(tmp_path / "grpo.zip", device="cpu")
    np.testing.assert_array_equal(loaded.start_curriculum.visits[env_id], curriculum.visits[env_id])
    np.testing.assert_array_equal(loaded.start_curriculum.success_rates[env_id], curriculum.success_rates[env_id])
    assert loaded.start_curriculum.draw([env_id], 0) == curriculum.draw([env_id], 0)  # the generator state too
