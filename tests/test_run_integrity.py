"""Run folders that survive crashes, resumes and bad input (issue #18), driven through ``pfrl-zoo``."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
from test_zoo_cli import ENV, ENV_NAME, GRPO_SMALL, PF_SMALL, _env, one_line_error, zoo

from pfrl_gym.progress import ProgressField
from pfrl_gym.zoo.checkpoints import complete_checkpoints
from pfrl_gym.zoo.errors import ZooError
from pfrl_gym.zoo.runs import FAILED_FILE, LOCK_FILE, latest_run_id, run_lock

#: PF-GRPO from scratch on PointReach: ~400 env steps an iteration, a checkpoint every 2 iterations
GRPO_ARGS = ["--algo", "pf_grpo", "--env", ENV, "--seed", "0", "--eval-freq", "-1", "--save-freq", "800"]
GRPO_PARAMS = ["-params", *GRPO_SMALL, "n_demos:4", "policy_kwargs:dict(trunk='mlp',mlp_hidden=[32,32])"]
TOTAL = 4000


def rows(run: Path) -> list[dict[str, str]]:
    with (run / "progress.csv").open() as file:
        return list(csv.DictReader(file))


def without_time(table: list[dict[str, str]]) -> list[dict[str, str]]:
    return [{k: v for k, v in row.items() if not k.startswith("time/") or k == "time/total_timesteps"} for row in table]


def start_and_signal(
    args: list[str],
    cwd: Path,
    run: Path,
    at_least: int,
    before_signal=None,
    sig: int = signal.SIGKILL,
    timeout: float = 120,
) -> tuple[int, subprocess.Popen]:
    """Start ``train ARGS``; send ``sig`` once a complete checkpoint of >= ``at_least`` steps exists.

    ``before_signal(process)`` runs just before the signal. Returns the checkpoint's steps and the
    process (already signalled; the caller waits for it).
    """
    process = subprocess.Popen(
        [sys.executable, "-m", "pfrl_gym.zoo.cli", "train", *args],
        cwd=cwd, env=_env(), stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True,
        # a shell's background job ignores SIGINT and its children inherit that: give the run Ctrl-C back
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )  # fmt: skip
    deadline = time.monotonic() + timeout
    while True:
        done = [c.num_timesteps for c in complete_checkpoints(run)] if run.is_dir() else []
        if done and max(done) >= at_least:
            if before_signal is not None:
                before_signal(process)
            os.kill(process.pid, sig)
            return max(done), process
        if process.poll() is not None:
            raise AssertionError(f"the run ended before a checkpoint at {at_least}:\n{process.stderr.read()}")
        if time.monotonic() > deadline:
            process.kill()
            process.wait()
            raise AssertionError("no checkpoint appeared")
        time.sleep(0.02)


def start_and_kill(args: list[str], cwd: Path, run: Path, at_least: int, timeout: float = 120) -> int:
    """Start ``train ARGS``; SIGKILL it once a complete checkpoint of >= ``at_least`` steps exists."""
    steps, process = start_and_signal(args, cwd, run, at_least, timeout=timeout)
    process.communicate()
    return steps


def descendants(pid: int) -> set[int]:
    """Every process below ``pid`` (its children, theirs, ...), read from /proc."""
    parents: dict[int, list[int]] = {}
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                ppid = int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1])
            except (OSError, IndexError, ValueError):
                continue
            parents.setdefault(ppid, []).append(int(entry.name))
    found, frontier = set(), [pid]
    while frontier:
        children = parents.get(frontier.pop(), [])
        found.update(children)
        frontier += children
    return found


def alive(pid: int) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"


@pytest.fixture(scope="module")
def grpo_runs(tmp_path_factory) -> tuple[Path, Path, Path]:
    """An uninterrupted PF-GRPO run, and the same run killed twice (-9) and resumed each time."""
    root = tmp_path_factory.mktemp("integrity")
    zoo("train", *GRPO_ARGS, "-n", str(TOTAL), *GRPO_PARAMS, cwd=root, timeout=300)
    whole = root / "logs" / "pf_grpo" / f"{ENV_NAME}_1"
    killed = root / "logs" / "pf_grpo" / f"{ENV_NAME}_2"
    start_and_kill([*GRPO_ARGS, "-n", str(TOTAL), *GRPO_PARAMS], root, killed, at_least=800)
    zoo("train", "--resume", str(killed), "-n", "2400", cwd=root, timeout=300)  # stops part-way: a budget of 2400
    start_and_kill(["--resume", str(killed), "-n", str(TOTAL)], root, killed, at_least=3200)
    zoo("train", "--resume", str(killed), "-n", str(TOTAL), cwd=root, timeout=300)
    return root, whole, killed


def test_killed_and_resumed_run_keeps_every_row_once_and_equals_the_uninterrupted_run(grpo_runs):
    _, whole, killed = grpo_runs
    steps = [int(float(row["time/total_timesteps"])) for row in rows(killed)]
    assert steps == sorted(set(steps)), steps  # no row lost or repeated across two kills and three resumes
    assert steps[-1] >= TOTAL
    # rollouts are seeded per iteration and the global generators are restored: the same rows exactly
    assert without_time(rows(killed)) == without_time(rows(whole))
    history = np.load(killed / "evaluations.npz")["timesteps"] if (killed / "evaluations.npz").exists() else []
    assert len(history) == len(set(history))


def test_only_the_newest_checkpoints_are_kept(grpo_runs):
    _, whole, killed = grpo_runs
    for run in (whole, killed):
        assert len(complete_checkpoints(run)) == 3  # --keep-checkpoints default
        assert not (run / LOCK_FILE).exists()
    assert len(list(whole.glob("rl_model_*_steps.zip"))) == 3


def test_resume_falls_back_past_a_truncated_checkpoint_and_names_it(grpo_runs, tmp_path):
    root, whole, _ = grpo_runs
    newest, older = complete_checkpoints(whole)[:2]
    data = newest.model_path.read_bytes()
    newest.model_path.write_bytes(data[: len(data) // 2])
    (whole / f"rl_model_{newest.num_timesteps + 1}_steps.json").write_text('{"num_timesteps": 12, "log')
    result = zoo("train", "--resume", str(whole), "-n", str(TOTAL + 800), cwd=root, timeout=300)
    assert f"skipping {newest.model_path.name}: it does not load" in result.stderr
    assert f"from {older.model_path.name}" in result.stdout
    steps = [int(float(row["time/total_timesteps"])) for row in rows(whole)]
    assert steps == sorted(set(steps)) and steps[-1] >= TOTAL + 800


def test_a_second_writer_of_a_run_folder_fails_at_once_and_a_stale_lock_is_taken_over(tmp_path):
    holder = subprocess.Popen([sys.executable, "-c", "import time; time.sleep(60)"])
    try:
        (tmp_path / LOCK_FILE).write_text(str(holder.pid))
        with pytest.raises(ZooError, match=f"being written by process {holder.pid}"):
            with run_lock(tmp_path):
                pass
    finally:
        holder.kill()
        holder.wait()
    with run_lock(tmp_path):  # its holder is dead now: the lock is stale
        assert (tmp_path / LOCK_FILE).read_text() == str(os.getpid())
    assert not (tmp_path / LOCK_FILE).exists()


@pytest.mark.parametrize(
    "args, says",
    [
        (["-params", "learning_rate:abc"], "learning_rate"),
        (["-params", "batch_size:1.5"], "batch_size"),
        (["-params", "batch_size:-3"], "batch_size"),
        (["--eval-episodes", "0"], "--eval-episodes"),
        (["--demos", "0"], "--demos"),
        (["-n", "-5"], "-n must be a positive"),
        (["-n", "0"], "-n must be a positive"),
    ],
)
def test_bad_values_are_refused_before_any_work(tmp_path, args, says):
    result = zoo("train", "--algo", "bc", "--env", ENV, *args, cwd=tmp_path, check=False)
    assert says in one_line_error(result)
    assert not (tmp_path / "logs").exists()  # no run folder for a refused command


def test_a_log_folder_that_is_a_file_is_refused_in_one_line(tmp_path):
    (tmp_path / "taken").write_text("")
    result = zoo("train", "--algo", "bc", "--env", ENV, "-f", "taken", cwd=tmp_path, check=False)
    assert "is a file" in one_line_error(result)


def test_a_failed_run_is_marked_and_never_the_latest(tmp_path):
    ok = zoo("train", "--algo", "bc", "--env", ENV, "-n", "5", "--eval-freq", "-1", "-params", *PF_SMALL, "n_demos:3",
             cwd=tmp_path)  # fmt: skip
    assert ok.returncode == 0
    bad = zoo("train", "--algo", "bc", "--env", ENV, "-n", "5", "-params", *PF_SMALL, "n_demos:3",
              "policy_kwargs:dict(trunk='nonsense')", cwd=tmp_path, check=False)  # fmt: skip
    assert bad.returncode == 2
    log_path = tmp_path / "logs" / "bc"
    assert (log_path / f"{ENV_NAME}_2" / FAILED_FILE).is_file()
    assert latest_run_id(log_path, ENV_NAME) == 1
    enjoyed = zoo("enjoy", "--algo", "bc", "--env", ENV, "-n", "2", cwd=tmp_path, check=False)
    assert enjoyed.returncode == 0, enjoyed.stderr  # the latest run that finished, not the failed one


def test_pretrained_from_another_env_names_both_ids(tmp_path):
    zoo("train", "--algo", "bc", "--env", ENV, "-n", "5", "--eval-freq", "-1", "-params", *PF_SMALL, "n_demos:3",
        cwd=tmp_path)  # fmt: skip
    other = "pfrl_gym/MetaWorld-reach-v3"
    result = zoo("train", "--algo", "pf_grpo", "--env", other, "--pretrained", f"logs/bc/{ENV_NAME}_1",
                 cwd=tmp_path, check=False)  # fmt: skip
    line = one_line_error(result)
    assert ENV in line and other in line


def test_field_refuses_rows_of_the_wrong_size_at_the_door():
    field = ProgressField(feature_dim=4, hidden_dim=16)
    with pytest.raises(ValueError, match="rows have 7 values but the field reads 4"):
        field.add_trajectory(np.zeros((5, 7), np.float32), success=True)
    field.add_trajectory(np.zeros((5, 4), np.float32), success=True)  # correct data is still accepted
    field.update(batch_size=8)
    with pytest.raises(ValueError, match="numbers"):
        field.add_trajectory([["a", "b", "c", "d"]] * 3, success=True)


def test_checkpoint_records_name_the_bad_file(tmp_path):
    (tmp_path / "rl_model_10_steps.json").write_text("{ not json")
    (tmp_path / "rl_model_20_steps.json").write_text(json.dumps({"num_timesteps": 20, "log_lines": {}}))
    problems: list[str] = []
    assert complete_checkpoints(tmp_path, problems) == []
    assert any("rl_model_10_steps.json is not a readable" in p for p in problems)
    assert any("rl_model_20_steps.json has no model" in p for p in problems)


def test_loading_random_bytes_as_a_field_names_the_file_and_gives_no_unsafe_advice(tmp_path):
    path = tmp_path / "progress_field.pth"
    path.write_bytes(np.random.default_rng(0).bytes(4096))
    with pytest.raises(ValueError, match="progress_field.pth is not a readable progress-field") as raised:
        ProgressField.load(path)
    assert "weights_only=False" not in str(raised.value)


def test_a_write_killed_midway_leaves_the_previous_file_whole(tmp_path):
    from pfrl_gym.zoo.files import replace_atomically

    path = tmp_path / "evaluations.npz"
    replace_atomically(lambda tmp: np.savez(tmp, timesteps=np.arange(3)), path)

    def interrupted(tmp: Path) -> None:
        tmp.write_bytes(b"PK\x03\x04 half an archive")
        raise KeyboardInterrupt  # the run is stopped while it writes

    with pytest.raises(KeyboardInterrupt):
        replace_atomically(interrupted, path)
    with np.load(path) as data:  # still the complete earlier history
        np.testing.assert_array_equal(data["timesteps"], np.arange(3))


@pytest.mark.skipif(not Path("/proc").is_dir(), reason="reads the process tree from /proc")
def test_ctrl_c_with_rollout_workers_saves_the_model_keeps_the_checkpoints_and_leaves_no_process(tmp_path):
    from pfrl_gym.algos.pf_grpo import PFGRPO

    run = tmp_path / "logs" / "pf_grpo" / f"{ENV_NAME}_1"
    workers: set[int] = set()
    steps, process = start_and_signal(
        [*GRPO_ARGS, "--workers", "2", "-n", "40000", *GRPO_PARAMS], tmp_path, run, at_least=800,
        before_signal=lambda p: workers.update(descendants(p.pid)), sig=signal.SIGINT,
    )  # fmt: skip
    stdout, stderr = process.communicate(timeout=120)
    assert process.returncode == 0, stderr
    assert "interrupted at" in stdout and "saved" in stdout
    assert len(workers) >= 2  # the two rollout workers (and the forkserver) were running
    deadline = time.monotonic() + 10
    while any(alive(pid) for pid in workers) and time.monotonic() < deadline:
        time.sleep(0.1)
    assert not [pid for pid in workers if alive(pid)]
    checkpoints = complete_checkpoints(run)
    assert checkpoints and max(c.num_timesteps for c in checkpoints) >= steps
    for path in [run / f"{ENV_NAME}.zip", *(c.model_path for c in checkpoints)]:
        assert PFGRPO.load(path, device="cpu").num_timesteps >= 800
    assert not (run / LOCK_FILE).exists() and not (run / FAILED_FILE).exists()
