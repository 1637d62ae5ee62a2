"""Run executors (pfrl_gym.zoo.executors): local processes and Ray tasks, and ``train --seeds`` on both.

The Ray tests share one local Ray instance (2 CPUs, no dashboard) and are skipped without Ray.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from concurrent.futures.process import BrokenProcessPool
from pathlib import Path

import pytest
import torch
import yaml
from stable_baselines3.common.save_util import load_from_zip_file

from pfrl_gym.zoo import cli
from pfrl_gym.zoo.errors import ZooError
from pfrl_gym.zoo.executors import (
    RAY_INSTALL_HINT,
    LocalExecutor,
    RayExecutor,
    RunExecutor,
    RunResources,
    failure_message,
    make_executor,
)

ENV = "pfrl_gym/PointReach-v0"
TINY_PF_AWR = [
    "--algo",
    "pf_awr",
    "--env",
    ENV,
    "--demos",
    "10",
    "--demo-noise",
    "1.5",
    "-n",
    "16",
    "--eval-freq",
    "8",
    "--eval-episodes",
    "2",
    "--verbose",
    "0",
    "-params",
    "batch_size:64",
    "field_kwargs:dict(hidden_dim=64)",
    "policy_kwargs:dict(trunk='mlp',mlp_hidden=[64,64])",
]


# ---------------------------------------------------------------- functions the workers run (module level)


def add(a: int, b: int) -> int:
    return a + b


def fail(message: str) -> None:
    raise RuntimeError(message)


def kill_self() -> None:
    os.kill(os.getpid(), signal.SIGKILL)


def kill_self_once(marker: str) -> str:
    """Dies on the first attempt (leaving ``marker``), succeeds on the next."""
    if not os.path.exists(marker):
        Path(marker).touch()
        kill_self()
    return "second attempt"


def write_pid_and_sleep(path: str) -> None:
    Path(path).write_text(str(os.getpid()))
    import time

    time.sleep(600)


def assigned_cpus() -> float:
    import ray

    return ray.get_runtime_context().get_assigned_resources()["CPU"]


# ------------------------------------------------------------------------------------- local


@pytest.mark.parametrize("in_process", [False, True])
def test_local_executor_returns_values_and_exceptions(in_process):
    with LocalExecutor(jobs=1 if in_process else 2, in_process=in_process) as executor:
        assert isinstance(executor, RunExecutor)
        sums = [executor.submit(add, i, 10, resources=RunResources()) for i in range(3)]
        failed = executor.submit(fail, "seed 3 diverged", resources=RunResources())
        assert [future.result() for future in sums] == [10, 11, 12]
        with pytest.raises(RuntimeError, match="seed 3 diverged"):
            failed.result()
        assert failure_message(failed.exception()) == "RuntimeError: seed 3 diverged"


def test_local_killed_worker_is_retried_and_costs_only_its_run(tmp_path):
    marker = tmp_path / "attempted"
    with LocalExecutor(jobs=1, max_retries=1) as executor:
        first = executor.submit(kill_self_once, str(marker), resources=RunResources())
        after = executor.submit(add, 1, 2, resources=RunResources())  # queued behind the dying run
        assert first.result(timeout=120) == "second attempt"
        assert after.result(timeout=120) == 3


def test_local_killed_worker_without_retries_is_reported_not_dropped():
    with LocalExecutor(jobs=2, max_retries=0) as executor:
        killed = executor.submit(kill_self, resources=RunResources())
        others = [executor.submit(add, i, 1, resources=RunResources()) for i in range(3)]
        with pytest.raises(BrokenProcessPool):
            killed.result(timeout=120)
        assert [future.result(timeout=120) for future in others] == [1, 2, 3]


DRIVER = """
import sys, time
from pfrl_gym.zoo.executors import LocalExecutor, RunResources
from test_executors import write_pid_and_sleep
executor = LocalExecutor(jobs=1)
executor.submit(write_pid_and_sleep, sys.argv[1], resources=RunResources())
time.sleep(600)
"""


@pytest.mark.skipif(not sys.platform.startswith("linux"), reason="the parent-death signal is Linux's")
@pytest.mark.parametrize("stop", [signal.SIGTERM, signal.SIGKILL])
def test_runs_end_when_their_driver_is_stopped(tmp_path, stop):
    pid_file = tmp_path / "run.pid"
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(Path(__file__).parent), os.environ.get("PYTHONPATH", "")])}
    driver = subprocess.Popen([sys.executable, "-c", DRIVER, str(pid_file)], env=env)
    try:
        for _ in range(1200):  # the run's process starts (spawn + imports) and writes its pid
            if pid_file.is_file() and pid_file.read_text():
                break
            time.sleep(0.1)
        run_pid = int(pid_file.read_text())
        os.kill(driver.pid, stop)
        driver.wait(timeout=30)
        for _ in range(100):
            try:
                os.kill(run_pid, 0)
            except ProcessLookupError:
                break
            time.sleep(0.1)
        else:
            os.kill(run_pid, signal.SIGKILL)
            pytest.fail(f"the run (pid {run_pid}) outlived its driver stopped by {stop.name}")
    finally:
        driver.kill()


def test_bad_executor_arguments_name_the_fix():
    with pytest.raises(ZooError, match="jobs must be >= 1"):
        LocalExecutor(jobs=0)
    with pytest.raises(ZooError, match="max_retries must be >= 0"):
        LocalExecutor(jobs=1, max_retries=-1)
    with pytest.raises(ZooError, match="use jobs=1"):
        LocalExecutor(jobs=2, in_process=True)
    with pytest.raises(ZooError, match="add --ray"):
        make_executor(2, ray_address="auto")
    with pytest.raises(ZooError, match=">= 0"):
        RunResources(cpus=-1)


def test_ray_missing_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # `import ray` raises ImportError
    with pytest.raises(ZooError) as error:
        make_executor(1, ray=True)
    assert RAY_INSTALL_HINT in str(error.value)


def test_command_line_without_ray_never_imports_it():
    code = (
        "import sys; import pfrl_gym.zoo.cli; from pfrl_gym.zoo.executors import make_executor; "
        "make_executor(2).shutdown(); "
        "print(sorted(m for m in sys.modules if m == 'ray' or m.startswith('ray.')))"
    )
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "[]"


def test_train_seeds_flag_mistakes():
    for flags, message in (
        (["--seeds", "1", "--seed", "2"], "keep one"),
        (["--seeds", "1", "1"], "repeats 1"),
        (["--jobs", "2"], "add --seeds"),
        (["--seeds", "1", "--algo", "nope"], "nope"),
    ):
        with pytest.raises(ZooError, match=message):
            args = cli.build_parser().parse_args(["train", *TINY_PF_AWR, *flags])
            args.handler(args, cli.build_parser())


def test_train_seeds_reports_a_failed_seed_and_finishes_the_others(tmp_path, monkeypatch, capsys):
    """A seed whose run raises is one reported line and exit status 1; the other seed's run completes."""
    monkeypatch.chdir(tmp_path)
    monkeypatch.setattr(cli, "_train_seed", _train_seed_failing_for_seed_1)
    assert cli.main(["train", *TINY_PF_AWR, "--seeds", "0", "1", "--jobs", "2", "-f", "logs"]) == 1
    out = capsys.readouterr().out
    assert "seed 1: failed: RuntimeError: seed 1 diverged" in out
    assert "1/2 seeds finished" in out
    assert len(list((tmp_path / "logs" / "pf_awr").iterdir())) == 1


def _train_seed_failing_for_seed_1(options, num_threads):
    if options.seed == 1:
        raise RuntimeError("seed 1 diverged")
    from pfrl_gym.zoo.cli import _train_seed

    return _train_seed(options, num_threads)


# --------------------------------------------------------------------------------------- Ray


@pytest.fixture(scope="module")
def ray_instance():
    """A local Ray instance for this module; the workers get this file's functions by value."""
    ray = pytest.importorskip("ray")
    ray.init(num_cpus=2, include_dashboard=False)
    # workers cannot import this test module by name: send its functions by value
    ray.cloudpickle.register_pickle_by_value(sys.modules[__name__])
    yield ray
    ray.shutdown()


def test_ray_executor_returns_values_and_requests_resources(ray_instance):
    executor = RayExecutor()
    assert isinstance(executor, RunExecutor)
    assert executor.submit(add, 2, 3, resources=RunResources()).result(timeout=60) == 5
    assert executor.submit(assigned_cpus, resources=RunResources(cpus=2)).result(timeout=60) == 2.0
    executor.shutdown()
    assert ray_instance.is_initialized(), "an executor must not stop a Ray instance it did not start"


def test_ray_exception_surfaces_with_worker_traceback_and_is_not_retried(ray_instance, tmp_path):
    executor = RayExecutor(max_retries=2)
    future = executor.submit(fail, "seed 3 diverged", resources=RunResources())
    with pytest.raises(RuntimeError, match="seed 3 diverged") as error:
        future.result(timeout=60)
    assert "in fail" in str(error.value)  # the worker's traceback text
    assert failure_message(error.value) == "RuntimeError: seed 3 diverged"


def test_ray_killed_worker_is_retried(ray_instance, tmp_path):
    marker = tmp_path / "attempted"
    future = RayExecutor(max_retries=1).submit(kill_self_once, str(marker), resources=RunResources())
    assert future.result(timeout=60) == "second attempt"
    assert marker.exists()


def test_ray_killed_worker_without_retries_is_an_error(ray_instance, tmp_path):
    marker = tmp_path / "attempted"
    future = RayExecutor(max_retries=0).submit(kill_self_once, str(marker), resources=RunResources())
    with pytest.raises(ray_instance.exceptions.WorkerCrashedError):
        future.result(timeout=60)
    assert "WorkerCrashedError" in failure_message(future.exception())


def _policies_by_seed(log_folder: Path) -> dict[int, dict[str, torch.Tensor]]:
    policies = {}
    for run in (log_folder / "pf_awr").iterdir():
        seed = yaml.safe_load(next(run.glob("*/args.yml")).read_text())["seed"]
        _, params, _ = load_from_zip_file(run / "pfrl_gym-PointReach-v0.zip")
        policies[seed] = params["policy"]
    return policies


def test_train_seeds_on_ray_matches_local_processes(ray_instance, tmp_path, monkeypatch, capsys):
    """The same seeds give the same files and the same trained weights locally and as Ray tasks."""
    monkeypatch.chdir(tmp_path)  # relative -f: the Ray workers' directory is not this one
    assert cli.main(["train", *TINY_PF_AWR, "--seeds", "0", "1", "--jobs", "2", "-f", "local"]) == 0
    assert cli.main(["train", *TINY_PF_AWR, "--seeds", "0", "1", "--ray", "-f", "ray"]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert lines.count("2/2 seeds finished") == 2
    assert sum(line.startswith(("seed 0: ", "seed 1: ")) and "success" in line for line in lines) == 4
    local, ray = _policies_by_seed(tmp_path / "local"), _policies_by_seed(tmp_path / "ray")
    assert sorted(local) == sorted(ray) == [0, 1]
    for seed in (0, 1):
        assert local[seed].keys() == ray[seed].keys()
        assert all(torch.equal(local[seed][name], ray[seed][name]) for name in local[seed])
    assert not all(torch.equal(local[0][name], local[1][name]) for name in local[0])
    assert _file_names(tmp_path / "local") == _file_names(tmp_path / "ray")


def _file_names(log_folder: Path) -> set[str]:
    """Paths under ``log_folder``, TensorBoard's (time and host stamped) event files as one pattern."""
    names = {str(path.relative_to(log_folder)) for path in log_folder.rglob("*")}
    return {
        name.split("events.out.tfevents.")[0] + "events.out.tfevents.*" if "tfevents" in name else name
        for name in names
    }
