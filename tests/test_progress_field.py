"""The Progress Field's claims on PointReach demos, persistence and input checks."""

import ast
import dataclasses
from pathlib import Path

import numpy as np
import pytest
import torch

import pfrl_gym.progress as progress_package
from pfrl_gym.data import Trajectory
from pfrl_gym.progress import ProgressField, advantages_from_values, value_order_correlation

SMALL = dict(hidden_dim=128, seed=0)


@pytest.fixture(scope="module")
def trained_field(point_reach_demos) -> ProgressField:
    field = ProgressField(feature_dim=4, **SMALL)
    for trajectory in point_reach_demos[:40]:
        field.add(trajectory)
    for _ in range(600):
        field.update(batch_size=256)
    return field


def test_learned_value_orders_held_out_successes(trained_field, point_reach_demos):
    held_out = [tr for tr in point_reach_demos[40:] if tr.success and tr.num_steps >= 3]
    assert len(held_out) >= 8
    vocs = [value_order_correlation(v) for v in trained_field.trajectory_values(held_out)]
    assert np.mean(vocs) >= 0.9


def test_backward_and_stalled_chunks_get_less_advantage(trained_field):
    goal = np.array([0.5, 0.5], dtype=np.float32)
    start = np.array([-0.5, -0.5], dtype=np.float32)
    toward = start + 0.1 * (goal - start) / np.linalg.norm(goal - start)
    away = start - 0.1 * (goal - start) / np.linalg.norm(goal - start)

    def advantage_of_first_step(next_position):
        positions = [start, next_position] + [goal + (next_position - goal) * (1 - k / 12) for k in range(1, 13)]
        observations = np.array([np.concatenate([p, goal]) for p in positions], dtype=np.float32)
        return trained_field.advantage(observations, task="point-reach", success=True)[0]

    forward, stalled, backward = map(advantage_of_first_step, (toward, start, away))
    assert forward > stalled > backward


def test_failure_uses_prototype_and_success_uses_own_terminal(trained_field, point_reach_demos):
    failure = next(tr for tr in point_reach_demos if not tr.success)
    task = trained_field.task_index("point-reach")
    prototype = trained_field.prototypes.get(task)
    assert prototype is not None and trained_field.prototype_ready("point-reach")
    with torch.no_grad():
        z = trained_field.target_head.embed(torch.as_tensor(failure.observations))
        expected_values = -torch.linalg.norm(z - prototype, dim=-1).numpy()
    expected = -1.0 + expected_values[1:] - expected_values[:-1]
    np.testing.assert_allclose(trained_field.advantage(failure.observations, "point-reach", False), expected, atol=1e-5)

    success = next(tr for tr in point_reach_demos if tr.success)
    with torch.no_grad():
        z = trained_field.target_head.embed(torch.as_tensor(success.observations))
        values = -torch.linalg.norm(z - z[-1], dim=-1).numpy()
    values[-1] = 0.0
    np.testing.assert_allclose(
        trained_field.advantage(success.observations, "point-reach", True),
        -1.0 + values[1:] - values[:-1],
        atol=1e-5,
    )


def test_group_goals_score_failures_toward_their_groups_successes(trained_field, point_reach_demos):
    successes = [tr for tr in point_reach_demos if tr.success][:2]
    failures = [tr for tr in point_reach_demos if not tr.success][:2]
    # group 0: two successes and a failure; group 1: a failure alone (keeps the task prototype)
    trajectories = [successes[0], failures[0], successes[1], failures[1]]
    groups = [0, 0, 0, 1]
    grouped = trained_field.trajectory_values(trajectories, groups=groups)
    plain = trained_field.trajectory_values(trajectories)
    with torch.no_grad():
        embed = trained_field.target_head.embed
        goal = (
            embed(torch.as_tensor(successes[0].observations[-1:]))
            + embed(torch.as_tensor(successes[1].observations[-1:]))
        ) / 2
        expected = -torch.linalg.norm(embed(torch.as_tensor(failures[0].observations)) - goal, dim=-1).numpy()
    np.testing.assert_allclose(grouped[1], expected, atol=1e-5)
    assert not np.allclose(grouped[1], plain[1])  # the prototype is another goal
    for k in (0, 2, 3):  # successes keep their own terminal, a lone failure the prototype
        np.testing.assert_array_equal(grouped[k], plain[k])
    with pytest.raises(ValueError, match="group indices"):
        trained_field.trajectory_values(trajectories, groups=[0, 0])


def test_failure_of_unseen_task_has_zero_advantage(trained_field):
    trained_field.add_trajectory(np.random.rand(6, 4).astype(np.float32), success=False, task="never-succeeded")
    assert not trained_field.prototype_ready("never-succeeded")
    adv = trained_field.advantage(np.random.rand(6, 4).astype(np.float32), "never-succeeded", success=False)
    assert np.all(adv == 0.0)


def test_prototype_values_score_every_row_toward_its_tasks_prototype(trained_field, point_reach_demos):
    failure = next(tr for tr in point_reach_demos if not tr.success)
    expected = trained_field.trajectory_values([failure])[0]  # a failure: toward the task prototype
    values = trained_field.prototype_values(failure.observations, ["point-reach"] * len(failure.observations))
    np.testing.assert_allclose(values, expected, atol=1e-6)
    mixed = trained_field.prototype_values(failure.observations[:2], ["point-reach", "never-seen"])
    assert np.isfinite(mixed[0]) and np.isnan(mixed[1])
    untrained = ProgressField(feature_dim=4, **SMALL)
    assert np.isnan(untrained.prototype_values(failure.observations[:1], ["point-reach"])).all()


def test_prototypes_move_only_with_successful_terminals(point_reach_demos):
    field = ProgressField(feature_dim=4, **SMALL)
    for trajectory in point_reach_demos:
        if not trajectory.success:
            field.add(trajectory)
    field.update(batch_size=64)
    assert not field.prototype_ready("point-reach")
    field.add(next(tr for tr in point_reach_demos if tr.success))
    for _ in range(30):
        field.update(batch_size=64)
    assert field.prototype_ready("point-reach")


def test_chunk_size_sets_distances_and_advantage_stride(point_reach_demos):
    field = ProgressField(feature_dim=4, chunk_size=4, **SMALL)
    trajectory = max(point_reach_demos, key=lambda tr: tr.num_steps)
    field.add(trajectory)
    batch = field.buffer.sample(128, field.rng)
    assert np.all(batch.t_next - batch.t == np.minimum(4, batch.g - batch.t))
    field.update(batch_size=32)
    assert field.advantage(trajectory.observations, "point-reach", True).shape == (trajectory.num_steps,)


def test_encoder_features_and_its_dimension_check(point_reach_demos):
    projection = torch.nn.Linear(4, 6)
    with pytest.raises(ValueError, match="observation_dim=4"):  # rows of 4 for a 6-feature head need an encoder
        ProgressField(feature_dim=6, **SMALL).add(point_reach_demos[0])
    field = ProgressField(feature_dim=6, observation_dim=4, **SMALL)
    field.add(point_reach_demos[0])
    metrics = field.update(batch_size=32, encoder=projection)
    assert np.isfinite(metrics["total_loss"])
    assert all(p.grad is None for p in projection.parameters())
    with pytest.raises(ValueError, match="dimension 6"):
        field.update(batch_size=32)


@pytest.mark.parametrize("head", ["scalar", "readout"])
def test_baseline_heads_train_with_the_same_interface(head, point_reach_demos):
    field = ProgressField(feature_dim=4, head=head, **SMALL)
    for trajectory in point_reach_demos[:10]:
        field.add(trajectory)
    first = field.update(batch_size=128)
    for _ in range(150):
        last = field.update(batch_size=128)
    assert last["step_loss"] < first["step_loss"]
    assert ("con_loss" in last) == (head == "readout")
    assert field.advantage(point_reach_demos[0].observations, "point-reach", True).shape == (
        point_reach_demos[0].num_steps,
    )


def test_loss_switches(point_reach_demos):
    field = ProgressField(feature_dim=4, losses="td_only", **SMALL)
    field.add(point_reach_demos[0])
    assert set(field.update(batch_size=32)) >= {"td_loss"}
    assert "step_loss" not in field.update(batch_size=32)
    field = ProgressField(feature_dim=4, losses=("step", "con"), **SMALL)
    field.add(point_reach_demos[0])
    assert {"step_loss", "con_loss"} <= set(field.update(batch_size=32)) and "td_loss" not in field.losses


def test_stitch_adds_expectile_td_toward_goals_from_any_trajectory(point_reach_demos):
    from pfrl_gym.progress.losses import expectile_td_loss

    assert "stitch" not in ProgressField(feature_dim=4, **SMALL).losses  # not one of the paper's terms
    plain = ProgressField(feature_dim=4, losses=("td", "step", "sub"), **SMALL)
    stitched = ProgressField(feature_dim=4, losses=("td", "step", "sub", "stitch"), lambda_stitch=0.5, **SMALL)
    for field in (plain, stitched):
        for demo in point_reach_demos[:3]:
            field.add(demo)
    batch = plain.sample(64)
    stitched.rng = np.random.default_rng(7)
    goal_rows = stitched.buffer.sample_rows(64, np.random.default_rng(7))
    # by hand, before the step: eq. pf_td from each t toward its drawn row, bootstrap 0 where t+ lands on it
    rows = lambda index: torch.as_tensor(stitched.buffer.observations[index])  # noqa: E731
    with torch.no_grad():
        value = stitched.head.score(stitched.head.embed(rows(batch.t)), stitched.head.embed(rows(goal_rows)))
        target = stitched.target_head.score(
            stitched.target_head.embed(rows(batch.t_next)), stitched.target_head.embed(rows(goal_rows))
        )
        expected = 0.5 * expectile_td_loss(value, target, torch.as_tensor(batch.t_next == goal_rows), 0.7)
    with_stitch, without = stitched.update(batch=batch), plain.update(batch=batch)  # same init, same batch
    assert with_stitch["stitch_td_loss"] == pytest.approx(float(expected), rel=1e-5)
    assert with_stitch["stitch_td_loss"] > 0.0 and "stitch_td_loss" not in without
    assert with_stitch["td_loss"] == without["td_loss"]
    assert with_stitch["total_loss"] == pytest.approx(without["total_loss"] + with_stitch["stitch_td_loss"], rel=1e-5)


def test_failure_targets_leave_failures_out_of_the_own_terminal_terms(point_reach_demos, tmp_path):
    failure = Trajectory(point_reach_demos[0].observations, False, point_reach_demos[0].task)
    fields = {}
    for targets in ("terminal", "upper", "none"):
        fields[targets] = ProgressField(feature_dim=4, failure_targets=targets, **SMALL)
        fields[targets].add(failure)
    batch = fields["terminal"].sample(32)
    metrics = {targets: field.update(batch=batch) for targets, field in fields.items()}  # same init, same batch
    assert metrics["none"]["td_loss"] == 0.0 and metrics["none"]["step_loss"] == 0.0
    assert metrics["terminal"]["step_loss"] > 0.0
    # as an upper bound, values nearer than the failure's own count cost nothing
    assert metrics["upper"]["step_loss"] < metrics["terminal"]["step_loss"]
    assert metrics["upper"]["td_loss"] == metrics["terminal"]["td_loss"]
    fields["upper"].save(tmp_path / "field.pt")
    assert ProgressField.load(tmp_path / "field.pt").config.failure_targets == "upper"
    with pytest.raises(ValueError, match="failure_targets must be one of"):
        ProgressField(feature_dim=4, failure_targets="ignore")


def test_success_targets_upper_bounds_the_step_count_of_successes(point_reach_demos, tmp_path):
    success = point_reach_demos[0]
    fields = {}
    for targets in ("terminal", "upper"):
        fields[targets] = ProgressField(feature_dim=4, success_targets=targets, **SMALL)
        fields[targets].add(success)
    batch = fields["terminal"].sample(32)
    metrics = {targets: field.update(batch=batch) for targets, field in fields.items()}  # same init, same batch
    assert metrics["terminal"]["step_loss"] > 0.0
    assert metrics["upper"]["step_loss"] < metrics["terminal"]["step_loss"]
    assert metrics["upper"]["td_loss"] == metrics["terminal"]["td_loss"]
    # the same batch as a failure under failure_targets "upper" gives the same one-sided step loss
    failed = ProgressField(feature_dim=4, failure_targets="upper", **SMALL)
    failed.add(Trajectory(success.observations, False, success.task))
    as_failure = failed.update(batch=dataclasses.replace(batch, success=np.zeros_like(batch.success)))
    assert as_failure["step_loss"] == pytest.approx(metrics["upper"]["step_loss"], rel=1e-6)
    fields["upper"].save(tmp_path / "field.pt")
    assert ProgressField.load(tmp_path / "field.pt").config.success_targets == "upper"
    with pytest.raises(ValueError, match="success_targets must be one of"):
        ProgressField(feature_dim=4, success_targets="none")


def test_save_load_round_trip_is_bit_exact(trained_field, point_reach_demos, tmp_path):
    path = tmp_path / "field.pt"
    trained_field.save(path)
    loaded = ProgressField.load(path)
    trajectories = point_reach_demos[:6]
    for a, b in zip(trained_field.advantages(trajectories), loaded.advantages(trajectories), strict=True):
        np.testing.assert_array_equal(a, b)
    obs = point_reach_demos[1].observations
    np.testing.assert_array_equal(trained_field.value(obs, obs[-1]), loaded.value(obs, obs[-1]))
    assert loaded.buffer.num_transitions == trained_field.buffer.num_transitions
    # training continues identically: same sampled batch, same optimiser state
    np.testing.assert_array_equal(trained_field.update(64)["total_loss"], loaded.update(64)["total_loss"])


def test_corrupt_checkpoint_raises(tmp_path):
    path = tmp_path / "broken.pt"
    path.write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="not a readable progress-field checkpoint"):
        ProgressField.load(path)
    with pytest.raises(FileNotFoundError):
        ProgressField.load(tmp_path / "missing.pt")


@pytest.mark.parametrize(
    "action, message",
    [
        (lambda f: f.update(batch_size=8), "empty"),
        (lambda f: f.add_trajectory(np.full((4, 4), np.inf, np.float32), True), "NaN or inf"),
        (lambda f: f.advantage(np.zeros((4, 5), np.float32)), "dimension 4"),
        (lambda f: f.value(np.full((2, 4), np.nan, np.float32), np.zeros(4, np.float32)), "NaN or inf"),
    ],
)
def test_bad_input_raises_value_error(action, message):
    with pytest.raises(ValueError, match=message):
        action(ProgressField(feature_dim=4, **SMALL))


@pytest.mark.parametrize(
    "kwargs, message",
    [
        (dict(losses=("td", "typo")), "unknown progress-field loss"),
        (dict(losses="w/o everything"), "unknown loss preset"),
        (dict(chunk_size=0), "chunk_size"),
        (dict(chunk_size=-2), "chunk_size"),
        (dict(head="scalar", losses=("td", "con")), "drop 'con'"),
        (dict(head="transformer"), "unknown progress head"),
    ],
)
def test_bad_configuration_raises_value_error(kwargs, message):
    with pytest.raises(ValueError, match=message):
        ProgressField(feature_dim=4, **kwargs)


def test_voc_metric():
    assert value_order_correlation([1, 2, 3, 4]) == pytest.approx(1.0)
    assert value_order_correlation([4, 3, 2, 1]) == pytest.approx(-1.0)
    assert value_order_correlation([2, 2, 2]) == 0.0
    assert value_order_correlation([1, 3, 2, 4]) == pytest.approx(0.8)


def test_progress_package_imports_neither_gymnasium_nor_sb3():
    for path in Path(progress_package.__file__).parent.glob("*.py"):
        tree = ast.parse(path.read_text())
        names = [a.name for n in ast.walk(tree) if isinstance(n, ast.Import) for a in n.names]
        names += [n.module or "" for n in ast.walk(tree) if isinstance(n, ast.ImportFrom)]
        assert not [n for n in names if n.split(".")[0] in {"gymnasium", "gym", "stable_baselines3"}], path


def test_trajectory_helper_types():
    trajectory = Trajectory(np.zeros((3, 2)), success=1, task="x")
    assert trajectory.observations.dtype == np.float32 and trajectory.success is True


def test_batch_advantages_match_trajectory_advantages(trained_field):
    batch = trained_field.sample(512)
    got = trained_field.batch_advantages(batch).numpy()
    for trajectory_index in np.unique(batch.g)[:10]:
        samples = np.flatnonzero(batch.g == trajectory_index)
        obs, success, task = next(
            (o, ok, k)
            for (o, ok, k), (start, rows, _, _) in zip(
                trained_field.buffer.trajectories(), trained_field.buffer._slots, strict=True
            )
            if start + rows - 1 == trajectory_index
        )
        expected = trained_field.advantage(obs, task, success)
        start = trajectory_index - (len(obs) - 1)
        np.testing.assert_allclose(got[samples], expected[batch.t[samples] - start], atol=1e-4)


def test_stride_scores_one_row_per_chunk(trained_field, point_reach_demos):
    obs = point_reach_demos[0].observations
    decisions = obs[::2] if (len(obs) - 1) % 2 == 0 else np.concatenate([obs[::2], obs[-1:]])
    stride_one = trained_field.advantage(decisions, "point-reach", True, stride=1)
    values = trained_field.trajectory_values([Trajectory(decisions, True, "point-reach")])[0]
    np.testing.assert_allclose(stride_one, -1.0 + values[1:] - values[:-1], atol=1e-6)


def test_progress_horizon_is_the_per_chunk_n_step_advantage():
    values = np.array([-6.0, -5.0, -5.0, -2.0, -1.0, 0.0])  # T = 5 chunks
    np.testing.assert_allclose(advantages_from_values([values], [5], stride=1)[0], [0.0, -1.0, 2.0, 0.0, 0.0])
    # k = 2: -1 + (V[t+2] - V[t]) / 2, and at the end the chunks that are left (at least 1)
    expected = [-1 + 1 / 2, -1 + 3 / 2, -1 + 4 / 2, -1 + 2 / 2, -1 + 1 / 1]
    np.testing.assert_allclose(advantages_from_values([values], [5], stride=1, horizon=2)[0], expected)
    # step-level rows (stride 2): chunks are counted in strides
    steps = np.array([-3.0, -2.5, -2.0, -1.5, -1.0])  # T = 4 rows = 2 chunks
    np.testing.assert_allclose(advantages_from_values([steps], [4], stride=2, horizon=2)[0], [0.0, 0.0, 0.0, -0.5])
    with pytest.raises(ValueError, match="horizon"):
        advantages_from_values([values], [5], stride=1, horizon=0)


def test_a_prototype_starts_at_its_first_successes_then_follows_their_ema():
    from pfrl_gym.progress.prototypes import GoalPrototypes

    prototypes = GoalPrototypes(embed_dim=2, momentum=0.9)
    embeddings = torch.tensor([[1.0, 0.0], [3.0, 2.0], [9.0, 9.0]])
    task, success = torch.tensor([0, 0, 0]), torch.tensor([True, True, False])
    assert prototypes.get(0) is None
    assert prototypes.update(embeddings, task, torch.zeros(3, dtype=torch.bool)) == 0  # failures only: nothing
    assert prototypes.get(0) is None
    prototypes.update(embeddings, task, success)
    torch.testing.assert_close(prototypes.get(0), torch.tensor([2.0, 1.0]))  # the first successes' mean
    prototypes.update(torch.tensor([[12.0, 11.0]]), torch.tensor([0]), torch.tensor([True]))
    torch.testing.assert_close(prototypes.get(0), 0.9 * torch.tensor([2.0, 1.0]) + 0.1 * torch.tensor([12.0, 11.0]))
