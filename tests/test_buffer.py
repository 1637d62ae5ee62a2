import numpy as np
import pytest

from pfrl_gym.data import Trajectory, TrajectoryBuffer


def _trajectory(length: int, value: float, success=True, task="a") -> Trajectory:
    obs = np.full((length + 1, 3), value, dtype=np.float32)
    obs[:, 0] = np.arange(length + 1)  # column 0 holds the step index
    return Trajectory(obs, success, task)


def test_tuples_follow_the_sampling_rules():
    buffer = TrajectoryBuffer(feature_dim=3, capacity=1000, chunk_size=3)
    for i, length in enumerate([5, 9, 2, 20]):
        buffer.add(_trajectory(length, float(i)))
    batch = buffer.sample(4096, np.random.default_rng(0))
    step = buffer.observations[:, 0]
    t, t_next, u, g = (step[batch.t], step[batch.t_next], step[batch.u], step[batch.g])
    same_trajectory = buffer.observations[:, 1]
    assert np.all(same_trajectory[batch.t] == same_trajectory[batch.g])
    assert np.all(t < g)
    assert np.all(t_next == np.minimum(t + 3, g))
    np.testing.assert_allclose(batch.chunks_to_goal, (g - t) / 3)
    assert np.all(batch.next_is_goal == (t_next == g))
    sub = batch.has_subgoal
    assert np.all((t_next[sub] < u[sub]) & (u[sub] < g[sub]))
    assert np.all(~sub == (g - t_next <= 1))
    np.testing.assert_allclose(batch.chunks_to_subgoal[sub], (u[sub] - t[sub]) / 3)


def test_sampling_is_uniform_over_transitions():
    buffer = TrajectoryBuffer(feature_dim=3, capacity=1000)
    buffer.add(_trajectory(10, 0.0))
    buffer.add(_trajectory(30, 1.0))
    batch = buffer.sample(40_000, np.random.default_rng(1))
    share_of_long = np.mean(buffer.observations[batch.t, 1] == 1.0)
    assert share_of_long == pytest.approx(30 / 40, abs=0.01)


def test_rows_are_drawn_uniformly_over_stored_steps_terminals_included():
    buffer = TrajectoryBuffer(feature_dim=3, capacity=1000)
    buffer.add(_trajectory(9, 0.0))  # 10 rows
    buffer.add(_trajectory(29, 1.0))  # 30 rows
    rows = buffer.sample_rows(40_000, np.random.default_rng(2))
    assert rows.min() >= 0 and rows.max() < 40
    assert np.mean(buffer.observations[rows, 1] == 1.0) == pytest.approx(30 / 40, abs=0.01)
    steps = buffer.observations[rows, 0]
    assert set(np.unique(steps[buffer.observations[rows, 1] == 0.0])) == set(range(10))  # terminal (step 9) too
    with pytest.raises(ValueError, match="empty buffer"):
        TrajectoryBuffer(feature_dim=3, capacity=10).sample_rows(1, np.random.default_rng(0))


def test_fifo_eviction_by_trajectory():
    buffer = TrajectoryBuffer(feature_dim=3, capacity=25)
    for i in range(5):
        buffer.add(_trajectory(7, float(i)))  # 8 rows each: 3 fit
    kept = [obs[0, 1] for obs, _, _ in buffer.trajectories()]
    assert kept == [2.0, 3.0, 4.0]
    assert buffer.num_steps == 24
    batch = buffer.sample(512, np.random.default_rng(0))
    assert set(np.unique(buffer.observations[batch.t, 1])) == {2.0, 3.0, 4.0}


def test_memory_is_four_bytes_per_dimension_per_step():
    buffer = TrajectoryBuffer(feature_dim=39, capacity=10_000)
    assert buffer.observations.nbytes == 4 * 39 * 10_000


def test_state_dict_round_trip():
    buffer = TrajectoryBuffer(feature_dim=3, capacity=100, chunk_size=2)
    buffer.add(_trajectory(4, 1.0, success=False, task=7))
    buffer.add(_trajectory(6, 2.0, success=True, task="b"))
    restored = TrajectoryBuffer.from_state_dict(buffer.state_dict())
    assert restored.tasks == [7, "b"]
    for (a, ok_a, k_a), (b, ok_b, k_b) in zip(buffer.trajectories(), restored.trajectories(), strict=True):
        np.testing.assert_array_equal(a, b)
        assert (ok_a, k_a) == (ok_b, k_b)


@pytest.mark.parametrize(
    "make, message",
    [
        (lambda: TrajectoryBuffer(3, chunk_size=0), "chunk_size"),
        (lambda: TrajectoryBuffer(3).add(_trajectory(3, np.nan)), "NaN"),
        (lambda: TrajectoryBuffer(4).add(_trajectory(3, 0.0)), "dimension"),
        (lambda: TrajectoryBuffer(3).sample(8, np.random.default_rng()), "empty"),
        (lambda: Trajectory(np.zeros((1, 3)), True), "T >= 1"),
    ],
)
def test_bad_input_raises(make, message):
    with pytest.raises(ValueError, match=message):
        make()


def test_action_chunks_are_padded_with_the_last_action():
    buffer = TrajectoryBuffer(feature_dim=3, capacity=100, chunk_size=3, action_dim=1)
    trajectory = _trajectory(5, 0.0)
    trajectory.actions = np.arange(5, dtype=np.float32)[:, None]  # a_t = t
    buffer.add(trajectory)
    batch = buffer.sample(256, np.random.default_rng(0))
    chunks = buffer.action_chunks(batch)
    t = buffer.observations[batch.t, 0].astype(int)
    expected = np.minimum(t[:, None] + np.arange(3), 4)
    np.testing.assert_array_equal(chunks, expected)
    restored = TrajectoryBuffer.from_state_dict(buffer.state_dict())
    np.testing.assert_array_equal(restored.action_chunks(batch), chunks)
    with pytest.raises(ValueError, match="stores actions of dimension 1"):
        buffer.add(_trajectory(3, 0.0))
