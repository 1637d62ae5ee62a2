"""Held-out tasks (issue #19): a field that never trains on a task, whose prototype comes from its first success."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
from conftest import Recorder, instructed_bc_checkpoint
from stable_baselines3.common.logger import Logger

from pfrl_gym.algos.pf_grpo import PFGRPO
from pfrl_gym.data import Trajectory, TrajectoryBuffer
from pfrl_gym.progress import ProgressField

POINT_REACH = "pfrl_gym/PointReach-v0"
TASK = "point-reach"  # PointReach's task_name: the task key of its demos and rollouts
QUICK = dict(n_groups=2, group_size=4, pf_updates_per_iteration=20, pf_batch_size=64, n_epochs=1, batch_size=64)


def as_task(trajectories: list[Trajectory], task: str, success: bool | None = None) -> list[Trajectory]:
    """Copies of ``trajectories`` labelled with ``task`` (and, given, a success flag)."""
    return [dataclasses.replace(t, task=task, success=t.success if success is None else success) for t in trajectories]


@pytest.fixture()
def two_task_field(point_reach_demos) -> ProgressField:
    """An untrained field holding successes of task "seen" and of task "held"."""
    successes = [t for t in point_reach_demos if t.success]
    field = ProgressField(feature_dim=4, hidden_dim=64, seed=0)
    for trajectory in as_task(successes[:15], "seen") + as_task(successes[15:25], "held"):
        field.add(trajectory)
    return field


def test_buffer_remove_tasks_keeps_the_other_tasks_and_every_index(point_reach_demos):
    buffer = TrajectoryBuffer(feature_dim=4)
    for trajectory in as_task(point_reach_demos[:3], "a") + as_task(point_reach_demos[3:5], "b"):
        buffer.add(trajectory)
    assert buffer.remove_tasks(["b"]) == 2
    assert len(buffer) == 3 and {task for _, _, task in buffer.trajectories()} == {"a"}
    assert buffer.tasks == ["a", "b"] and buffer.task_index("b") == 1  # indices keep their meaning
    assert buffer.sample(32, np.random.default_rng(0)).task.tolist() == [0] * 32
    buffer.add(as_task(point_reach_demos[5:6], "b")[0])
    assert buffer.task_index("b") == 1 and len(buffer) == 4


def test_a_held_out_task_gets_its_prototype_from_its_first_success_and_not_before(two_task_field, point_reach_demos):
    field = two_task_field
    assert field.hold_out_tasks(["held"]) == 10
    for _ in range(30):
        field.update(batch_size=64)
    assert field.prototype_ready("seen") and not field.prototype_ready("held")
    failures = as_task(point_reach_demos[30:34], "held", success=False)
    for trajectory in failures:  # the held-out task met online, failing
        field.add(trajectory)
    for _ in range(30):
        field.update(batch_size=64)
    assert not field.prototype_ready("held")
    assert field.trajectory_values(failures[:1]) == [None]  # no goal yet: the documented fallback
    assert not np.any(field.advantages(failures[:1])[0])
    success = as_task([t for t in point_reach_demos[30:] if t.success][:1], "held")[0]
    field.add(success)
    for _ in range(60):  # until a batch draws its terminal
        field.update(batch_size=64)
        if field.prototype_ready("held"):
            break
    assert field.prototype_ready("held")
    assert field.trajectory_values(failures[:1])[0] is not None


def test_hold_out_refuses_a_trained_field_and_an_unknown_task(two_task_field):
    with pytest.raises(ValueError, match=r"holds the tasks \['seen', 'held'\]"):
        two_task_field.hold_out_tasks(["helt"])
    two_task_field.update(batch_size=64)
    with pytest.raises(ValueError, match="has trained"):
        two_task_field.hold_out_tasks(["held"])


def test_a_field_saved_from_a_subset_loads_and_scores_a_new_task(two_task_field, point_reach_demos, tmp_path):
    two_task_field.hold_out_tasks(["held"])
    for _ in range(200):
        two_task_field.update(batch_size=128)
    two_task_field.save(tmp_path / "field.pt")
    field = ProgressField.load(tmp_path / "field.pt")
    new_success = as_task([t for t in point_reach_demos[40:] if t.success and t.num_steps >= 4][:3], "new")
    values = field.trajectory_values(new_success)
    for v, trajectory in zip(values, new_success, strict=True):
        assert v is not None and np.isfinite(v).all() and len(v) == trajectory.num_steps + 1
    # toward its own terminal, a success of a task the field never saw still gains value as it goes
    assert np.mean([v[-1] - v[0] for v in values]) > 0
    assert not field.prototype_ready("new")
    assert field.trajectory_values(as_task(new_success[:1], "new", success=False)) == [None]


@pytest.fixture(scope="module")
def bc_start(point_reach_demos, tmp_path_factory) -> str:
    """A BC checkpoint (the field untrained, the demos of PointReach's task in its buffer)."""
    return instructed_bc_checkpoint(point_reach_demos[:20], tmp_path_factory.mktemp("bc") / "bc.zip", 50)


def test_pf_grpo_holds_a_task_out_of_a_bc_start_and_learns_it_online(bc_start, tmp_path):
    model = PFGRPO.from_pretrained(bc_start, POINT_REACH, **QUICK, seed=0, field_holdout_tasks=[TASK])
    recorder = Recorder()
    model.set_logger(Logger(None, [recorder]))
    assert len(model.progress_field.buffer) == 0  # the warm-up has nothing of the held-out task to learn from
    assert not model.progress_field.prototype_ready(TASK)
    model.learn(1, log_interval=1)
    assert len(model.progress_field.buffer) == 8  # the rollouts of the held-out task, added online
    succeeded = recorder.rows[-1]["rollout/success_rate"] > 0
    assert succeeded  # the BC start succeeds sometimes, so the first iteration sets the prototype
    assert model.progress_field.prototype_ready(TASK)
    model.save(tmp_path / "heldout.zip")  # a held-out run loads (for --resume, enjoy) with its field as saved
    loaded = PFGRPO.load(tmp_path / "heldout.zip")
    assert list(loaded.field_holdout_tasks) == [TASK] and len(loaded.progress_field.buffer) == 8
    assert loaded.progress_field.prototype_ready(TASK)


def test_pf_grpo_holdout_checks(bc_start):
    with pytest.raises(ValueError, match="holds the tasks"):
        PFGRPO.from_pretrained(bc_start, POINT_REACH, **QUICK, field_holdout_tasks=["reach-v3"])
    with pytest.raises(ValueError, match="list of task names"):
        PFGRPO.from_pretrained(bc_start, POINT_REACH, **QUICK, field_holdout_tasks=TASK)


def test_a_bc_start_can_change_its_field_head_and_a_trained_field_cannot(bc_start, point_reach_demos, tmp_path):
    model = PFGRPO.from_pretrained(bc_start, POINT_REACH, **QUICK, seed=0, field_kwargs={"head": "scalar"})
    field = model.progress_field
    assert field.config.head == "scalar" and "con" not in field.losses
    assert len(field.buffer) == 20 and field.num_updates == 0  # the BC start's demos came along
    model.set_logger(Logger(None, []))
    model.learn(1, log_interval=0)
    assert field.num_updates > 0 and len(field.buffer) == 28
    trained = tmp_path / "trained.zip"
    model.save(trained)  # a PF-GRPO checkpoint loads as a start too; its field has trained
    with pytest.raises(ValueError, match="cannot change its head"):
        PFGRPO.from_pretrained(trained, POINT_REACH, **QUICK, field_kwargs={"head": "field"})
