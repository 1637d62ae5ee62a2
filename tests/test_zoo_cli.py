"""``pfrl-zoo`` driven as users drive it: in a subprocess, on PointReach, with tiny budgets.

Runs are shared through module fixtures (the PF-AWR run that is killed and resumed is the
one PF-GRPO starts from, and the one enjoyed and plotted), so every command runs once.
"""

from __future__ import annotations

import json
import os
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from stable_baselines3.common.save_util import load_from_zip_file

from pfrl_gym.zoo import cli
from pfrl_gym.zoo.algos import ALGORITHMS, get_algo, register_with_rl_zoo
from pfrl_gym.zoo.config import config_dir, config_entry_key, resolve_config
from pfrl_gym.zoo.envs import EVAL_SEED_BASE, evaluation_seeds
from pfrl_gym.zoo.errors import ZooError

ENV = "pfrl_gym/PointReach-v0"
ENV_NAME = "pfrl_gym-PointReach-v0"
# small networks and batches for the PF algorithms, so that a gradient step takes milliseconds
PF_SMALL = ["batch_size:64", "field_kwargs:dict(hidden_dim=64)", "policy_kwargs:dict(trunk='mlp',mlp_hidden=[64,64])"]
GRPO_SMALL = ["n_groups:2", "group_size:2", "pf_updates_per_iteration:2", "batch_size:64", "n_epochs:1"]
PPO_SMALL = ["n_envs:1", "n_steps:32", "batch_size:32", "n_epochs:1"]


def zoo(*args: str, cwd: Path, check: bool = True, timeout: float = 120) -> subprocess.CompletedProcess:
    """Run ``pfrl-zoo ARGS`` (as ``python -m pfrl_gym.zoo.cli``) and return the finished process."""
    result = subprocess.run(
        [sys.executable, "-m", "pfrl_gym.zoo.cli", *args],
        cwd=cwd,
        env=_env(),
        capture_output=True,
        text=True,
        timeout=timeout,
    )
    if check and result.returncode != 0:
        raise AssertionError(
            f"pfrl-zoo {' '.join(args)} failed ({result.returncode}):\n{result.stdout}\n{result.stderr}"
        )
    return result


def _env() -> dict[str, str]:
    return {**os.environ, "OMP_NUM_THREADS": "1", "MKL_NUM_THREADS": "1", "PFRL_ZOO_TRACEBACK": ""}


def run_dir(root: Path, algo: str, k: int = 1) -> Path:
    return root / "logs" / algo / f"{ENV_NAME}_{k}"


def saved_timesteps(model_zip: Path) -> int:
    data, _, _ = load_from_zip_file(model_zip, device="cpu")
    return int(data["num_timesteps"])


def kill_after_first_checkpoint(args: list[str], cwd: Path, run: Path, timeout: float = 90) -> None:
    """Start ``pfrl-zoo train ARGS``, SIGKILL it as soon as a complete checkpoint exists."""
    process = subprocess.Popen(
        [sys.executable, "-m", "pfrl_gym.zoo.cli", "train", *args],
        cwd=cwd,
        env=_env(),
        stdout=subprocess.DEVNULL,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        deadline = time.monotonic() + timeout
        while not list(run.glob("rl_model_*_steps.json")):
            if process.poll() is not None:
                raise AssertionError(f"the run ended before its first checkpoint:\n{process.stderr.read()}")
            if time.monotonic() > deadline:
                raise AssertionError("no checkpoint appeared")
            time.sleep(0.05)
    finally:
        process.kill()
        process.wait()
        process.stderr.close()


def last_checkpoint_steps(run: Path) -> int:
    return max(json.loads(path.read_text())["num_timesteps"] for path in run.glob("rl_model_*_steps.json"))


def assert_resumed(run: Path, before: int, total: int, stdout: str) -> None:
    """The resumed run starts at the checkpoint, keeps its step count and its records continue without repeats."""
    assert f"from rl_model_{before}_steps.zip" in stdout
    assert saved_timesteps(run / f"{ENV_NAME}.zip") >= total
    later = [int(p.name.split("_")[2]) for p in run.glob("rl_model_*_steps.json")]
    assert max(later) > before
    history = np.load(run / "evaluations.npz")["timesteps"]
    assert (np.diff(history) > 0).all(), history  # no evaluation repeated or lost across the kill
    assert history[-1] >= total and (history <= before).any()
    command = (run / ENV_NAME / "command.txt").read_text().splitlines()
    assert len(command) == 2 and "--resume" in command[1]


def one_line_error(result: subprocess.CompletedProcess) -> str:
    assert result.returncode == 2, (result.returncode, result.stdout, result.stderr)
    lines = result.stderr.strip().splitlines()
    assert len(lines) == 1 and "Traceback" not in result.stderr, result.stderr
    assert lines[0].startswith("pfrl-zoo: error: ")
    return lines[0]


# --------------------------------------------------------------------------------------- fixtures


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    return tmp_path_factory.mktemp("zoo")


@pytest.fixture(scope="module")
def dataset(root: Path) -> Path:
    path = root / "demos"
    result = zoo("collect", "--env", ENV, "-n", "12", "--noise", "1.5", "--path", str(path), cwd=root)
    assert "expert success rate" in result.stdout and str(path) in result.stdout
    return path


@pytest.fixture(scope="module")
def ppo_run(root: Path) -> tuple[Path, str]:
    """A PPO run, killed after its first checkpoint and resumed; its config gives the env a huge goal radius."""
    conf = root / "ppo_wide_goal.yml"
    conf.write_text(
        yaml.safe_dump({ENV: {"n_timesteps": 10**6, "policy": "MlpPolicy", "env_kwargs": {"success_radius": 5.0}}})
    )
    run = run_dir(root, "ppo")
    common = ["--algo", "ppo", "--env", ENV, "--seed", "0", "-conf", str(conf), "--eval-freq", "64"]
    kill_after_first_checkpoint(
        [*common, "--save-freq", "64", "--eval-episodes", "2", "-params", *PPO_SMALL], root, run
    )
    before = last_checkpoint_steps(run)
    result = zoo("train", "--resume", str(run), "-n", str(before + 64), cwd=root)
    return run, result.stdout


@pytest.fixture(scope="module")
def awr_run(root: Path) -> tuple[Path, int, str]:
    """A PF-AWR run on auto-collected demos, killed after its first checkpoint and resumed (latest run)."""
    run = run_dir(root, "pf_awr")
    args = ["--algo", "pf_awr", "--env", ENV, "--seed", "0", "--demos", "10", "--demo-noise", "1.5"]
    kill_after_first_checkpoint(
        [*args, "-n", "100000", "--save-freq", "8", "--eval-freq", "8", "--eval-episodes", "2", "-params", *PF_SMALL],
        root,
        run,
    )
    before = last_checkpoint_steps(run)
    result = zoo("train", "--algo", "pf_awr", "--env", ENV, "--resume", "-n", str(before + 16), cwd=root)
    return run, before, result.stdout


# ------------------------------------------------------------------------------------- training


def test_ppo_run_folder_and_eval_env_kwargs(ppo_run):
    run, _ = ppo_run
    params = run / ENV_NAME
    for name in (f"{ENV_NAME}.zip", "best_model.zip", "0.monitor.csv", "progress.csv", "evaluations.npz"):
        assert (run / name).is_file(), name
    assert list(run.glob("events.out.tfevents.*"))
    config = yaml.safe_load((params / "config.yml").read_text())
    assert config["env_kwargs"] == {"success_radius": 5.0} and config["hyperparams"]["n_steps"] == 32
    assert yaml.safe_load((params / "args.yml").read_text())["algo"] == "ppo"
    assert "pfrl_gym.zoo.cli train --algo ppo" in (params / "command.txt").read_text()
    # the YAML env kwargs reach the evaluation env: within radius 5 every episode succeeds at step 1
    evaluations = np.load(run / "evaluations.npz")
    assert evaluations["successes"].all() and (evaluations["ep_lengths"] == 1).all()
    assert "eval/success_rate" in (run / "progress.csv").read_text().splitlines()[0]


def test_ppo_resume_continues_step_count(ppo_run):
    run, stdout = ppo_run
    before = int(stdout.split("from rl_model_")[1].split("_")[0])
    assert_resumed(run, before, before + 64, stdout)
    # monitor rows are cut back to the checkpoint, then appended to (one header, lengths sum up)
    monitor = (run / "0.monitor.csv").read_text().splitlines()
    assert sum(line.startswith("#") for line in monitor) == 1 and monitor[1] == "r,l,t"


def test_pf_awr_resume_continues_step_count(awr_run):
    run, before, stdout = awr_run
    assert_resumed(run, before, before + 16, stdout)
    assert (run / "demos" / "data" / "metadata.json").is_file()  # --demos collected into the run


def test_sac_checkpoints_keep_latest_replay_buffer(root):
    run = run_dir(root, "sac")
    zoo(
        "train",
        "--algo",
        "sac",
        "--env",
        ENV,
        "-n",
        "60",
        "--seed",
        "0",
        "--save-freq",
        "20",
        "--eval-freq",
        "60",
        "--eval-episodes",
        "2",
        "-params",
        "learning_starts:20",
        "buffer_size:1000",
        cwd=root,
    )
    assert saved_timesteps(run / f"{ENV_NAME}.zip") == 60
    assert sorted(p.name for p in run.glob("rl_model_*_steps.zip"))[-1] == "rl_model_60_steps.zip"
    assert [p.name for p in run.glob("rl_model_replay_buffer_*")] == ["rl_model_replay_buffer_60_steps.pkl"]


@pytest.fixture(scope="module")
def bc_run(root: Path, dataset: Path) -> Path:
    zoo(
        "train",
        "--algo",
        "bc",
        "--env",
        ENV,
        "-n",
        "10",
        "--seed",
        "0",
        "--dataset",
        str(dataset),
        "--eval-freq",
        "10",
        "--eval-episodes",
        "2",
        "-params",
        *PF_SMALL,
        cwd=root,
    )
    return run_dir(root, "bc")


def test_bc_trains_on_a_collected_dataset(bc_run):
    run = bc_run
    assert saved_timesteps(run / f"{ENV_NAME}.zip") == 10
    assert "beta" not in yaml.safe_load((run / ENV_NAME / "config.yml").read_text())["hyperparams"]
    assert not (run / "demos").exists()


@pytest.mark.parametrize(("algo", "source"), [("pf_grpo", "pf_awr"), ("grpo", "bc")])
def test_online_algorithms_start_from_offline_runs(root, awr_run, bc_run, algo, source):
    zoo(
        "train",
        "--algo",
        algo,
        "--env",
        ENV,
        "-n",
        "20",
        "--seed",
        "0",
        "--pretrained",
        str(run_dir(root, source)),
        "--eval-freq",
        "20",
        "--eval-episodes",
        "2",
        "--save-freq",
        "20",
        "-P",  # the progress bar counts env steps, not PF-GRPO's callback calls
        "-params",
        *GRPO_SMALL,
        cwd=root,
    )
    run = run_dir(root, algo)
    assert saved_timesteps(run / f"{ENV_NAME}.zip") >= 20  # whole iterations: 4 episodes of <= 10 chunks
    config = yaml.safe_load((run / ENV_NAME / "config.yml").read_text())
    source_config = yaml.safe_load((run_dir(root, source) / ENV_NAME / "config.yml").read_text())
    assert config["chunk_size"] == source_config["chunk_size"]
    assert len(np.load(run / "evaluations.npz")["timesteps"]) == 1


# --------------------------------------------------------------------------- collect, enjoy, plot


def test_collect_refuses_to_overwrite(root, dataset):
    line = one_line_error(zoo("collect", "--env", ENV, "-n", "2", "--path", str(dataset), cwd=root, check=False))
    assert "--overwrite" in line


def test_enjoy_prints_success_rate_and_writes_video(root, awr_run):
    result = zoo("enjoy", "--algo", "pf_awr", "--env", ENV, "-f", "logs", "-n", "3", "--video", "reach.mp4", cwd=root)
    assert "success rate:" in result.stdout and "/3 episodes" in result.stdout
    assert (root / "reach.mp4").stat().st_size > 0


def test_plot_curves_and_progress_field_values(root, ppo_run, awr_run):
    awr, _, _ = awr_run
    zoo("plot", "curves", str(ppo_run[0]), str(awr), "-o", "curves.png", cwd=root)
    zoo("plot", "value", str(awr), "--dataset", str(awr / "demos"), "--episodes", "0", "1", "-o", "value.png", cwd=root)
    for name in ("curves.png", "value.png"):
        assert (root / name).read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_pipeline_reports_success_after_each_stage(root):
    result = zoo(
        "pipeline",
        "--env",
        ENV,
        "--demos",
        "8",
        "--awr-timesteps",
        "10",
        "--grpo-timesteps",
        "20",
        "--eval-episodes",
        "2",
        "-f",
        "pipeline_logs",
        cwd=root,
        timeout=300,
    )
    for stage in ("PF-AWR: success rate", "PF-AWR sampled: success rate", "PF-GRPO: success rate"):
        assert stage in result.stdout
    assert "success before online training" in result.stdout
    summary = yaml.safe_load((root / "pipeline_logs" / "pipeline" / f"{ENV_NAME}_1" / "summary.yml").read_text())
    assert [stage["stage"] for stage in summary["stages"]] == ["expert demos", "PF-AWR", "PF-AWR sampled", "PF-GRPO"]


# ------------------------------------------------------------------------------------------ errors


@pytest.mark.parametrize(
    ("args", "expected"),
    [
        (
            ["--algo", "ppo", "--env", "PointReach-v0"],
            "unknown env 'PointReach-v0'; did you mean 'pfrl_gym/PointReach-v0'?",
        ),
        (["--algo", "ppo2", "--env", ENV], "unknown algo 'ppo2'; did you mean 'ppo'?"),
        (["--algo", "ppo", "--env", ENV, "-params", "lerning_rate:0.1"], "did you mean 'learning_rate'?"),
    ],
)
def test_errors_are_one_line(root, args, expected):
    line = one_line_error(zoo("train", *args, cwd=root, check=False))
    assert expected in line


def test_pretrained_with_other_spaces_is_one_line_error(root, awr_run):
    run, _, _ = awr_run
    args = ["train", "--algo", "pf_grpo", "--env", ENV, "--pretrained", str(run), "-params", "chunk_size:2"]
    line = one_line_error(zoo(*args, cwd=root, check=False))
    assert "action space" in line and "chunk_size" in line


def test_resume_refuses_changed_flags(root, ppo_run):
    line = one_line_error(zoo("train", "--resume", str(ppo_run[0]), "--seed", "3", cwd=root, check=False))
    assert "--seed" in line


# ----------------------------------------------------------------------------- in-process checks


def test_registry_matches_cli_and_rl_zoo():
    import rl_zoo3

    assert set(cli._ALGO_NAMES) == set(ALGORITHMS)
    register_with_rl_zoo()
    assert rl_zoo3.ALGOS["pf_awr"] is get_algo("pf_awr").algo_class
    assert get_algo("bc").fixed == {"beta": None} and get_algo("grpo").fixed == {"lambda_prog": 0.0}


@pytest.mark.parametrize("algo", sorted(ALGORITHMS))
def test_every_zoo_config_entry_is_valid(algo):
    table = yaml.safe_load((config_dir() / f"{algo}.yml").read_text())
    assert "default" in table and ENV in table
    assert config_entry_key(table, "pfrl_gym/MetaWorld-peg-insert-side-v3") == "pfrl_gym/MetaWorld-*-v3"
    for env_id in table:
        config = resolve_config(get_algo(algo), env_id)
        assert config.n_timesteps > 0
        assert (config.chunk_size is not None) == get_algo(algo).chunked


def test_config_entries_resolve_exact_id_then_pattern_then_default(tmp_path):
    table = {"default": {}, "pfrl_gym/MetaWorld-*-v3": {}, "pfrl_gym/MetaWorld-MT10-v3": {}}
    assert config_entry_key(table, "pfrl_gym/MetaWorld-MT10-v3") == "pfrl_gym/MetaWorld-MT10-v3"
    assert config_entry_key(table, "pfrl_gym/MetaWorld-basketball-v3") == "pfrl_gym/MetaWorld-*-v3"
    assert config_entry_key(table, "pfrl_gym/PointReach-v0") == "default"
    assert config_entry_key({"pfrl_gym/MetaWorld-*-v3": {}}, "pfrl_gym/PointReach-v0") is None
    # a Meta-World task no config names gets the tuned Meta-World entry, not the generic default
    ppo = resolve_config(get_algo("ppo"), "pfrl_gym/MetaWorld-basketball-v3")
    assert ppo.env_kwargs == {"reward_type": "dense"} and ppo.source.endswith("ppo.yml:pfrl_gym/MetaWorld-*-v3")
    pf_grpo = resolve_config(get_algo("pf_grpo"), "pfrl_gym/MetaWorld-basketball-v3").hyperparams
    assert pf_grpo["progress_credit"] == "episode" and pf_grpo["stall_patience"] == 20
    for aloha in ("pfrl_gym/AlohaInsertion-v0", "pfrl_gym/AlohaTransferCube-v0"):  # benchmarks/aloha-ft/notes.md
        pf_grpo = resolve_config(get_algo("pf_grpo"), aloha).hyperparams
        chosen = (pf_grpo["progress_groups"], pf_grpo["progress_credit"], pf_grpo["temperature"])
        assert chosen == ("mixed", "episode", 0.25)
    conf = tmp_path / "only_metaworld.yml"
    conf.write_text('"pfrl_gym/MetaWorld-*-v3": {n_timesteps: 10}\n')
    with pytest.raises(ZooError, match="no pattern matching it and no 'default' entry"):
        resolve_config(get_algo("ppo"), "pfrl_gym/PointReach-v0", conf_file=conf)


def test_cli_env_kwargs_override_config_entries():
    config = resolve_config(get_algo("ppo"), "pfrl_gym/MetaWorld-reach-v3", env_kwargs={"terminate_on_success": False})
    assert config.env_kwargs == {"reward_type": "dense", "terminate_on_success": False}
    with pytest.raises(ZooError, match="fixed to None by --algo bc"):
        resolve_config(get_algo("bc"), ENV, overrides={"beta": 1.0})
    with pytest.raises(ZooError, match="use --seed"):
        resolve_config(get_algo("ppo"), ENV, overrides={"seed": 1})


def test_workers_flag_sets_n_workers_of_the_group_algorithms_only():
    parser = cli.build_parser()
    args = parser.parse_args(["train", "--algo", "grpo", "--env", ENV, "--workers", "2", "-params", "n_epochs:2"])
    assert cli._train_options(args).hyperparams == {"n_epochs": 2, "n_workers": 2}
    with pytest.raises(ZooError, match="--workers steps the rollout envs of pf_grpo, grpo, pf_awr_online; bc has none"):
        cli._train_options(parser.parse_args(["train", "--algo", "bc", "--env", ENV, "--workers", "2"]))
    args = parser.parse_args(["train", "--algo", "pf_grpo", "--env", ENV, "--workers", "auto"])
    assert cli._train_options(args).hyperparams == {"n_workers": "auto"}
    for bad in ("0", "two"):
        with pytest.raises(SystemExit):
            parser.parse_args(["train", "--algo", "grpo", "--env", ENV, "--workers", bad])


def test_n_workers_auto_is_the_metaworld_default_and_a_valid_value_only_as_auto():
    assert resolve_config(get_algo("pf_grpo"), "pfrl_gym/MetaWorld-door-open-v3").hyperparams["n_workers"] == "auto"
    assert resolve_config(get_algo("grpo"), "pfrl_gym/AlohaInsertion-v0").hyperparams["n_workers"] == "auto"
    assert "n_workers" not in resolve_config(get_algo("grpo"), ENV).hyperparams  # PointReach: in-process
    with pytest.raises(ZooError, match="n_workers .* must be an int"):
        resolve_config(get_algo("grpo"), ENV, overrides={"n_workers": "many"})
    with pytest.raises(ZooError, match="n_workers .* must be > 0"):
        resolve_config(get_algo("grpo"), ENV, overrides={"n_workers": 0})


def test_seeds_side_by_side_share_the_cpus_of_auto_workers(monkeypatch):
    from pfrl_gym.algos import rollout_workers
    from pfrl_gym.zoo.executors import workers_per_run

    monkeypatch.setattr(rollout_workers, "usable_cpus", lambda: 8)
    assert [workers_per_run(jobs) for jobs in (1, 2, 3, 8, 16)] == [8, 4, 2, 1, 1]
    assert workers_per_run(2, ray=True) == 1


def test_evaluation_seeds_follow_the_metaworld_protocol():
    class Variations:
        unwrapped = type("Unwrapped", (), {"num_variations": 50})()

    class NoVariations:
        unwrapped = object()

    assert evaluation_seeds(Variations()) == list(range(50))  # each variation once, reset(seed=k)
    assert evaluation_seeds(NoVariations(), 3) == [EVAL_SEED_BASE, EVAL_SEED_BASE + 1, EVAL_SEED_BASE + 2]


def test_collect_holds_demos_past_success_from_the_cli_and_the_zoo_key_is_checked(tmp_path):
    from pfrl_gym.data.demos import load_demos

    reach = "pfrl_gym/MetaWorld-reach-v3"
    for name, extra in (("ended", []), ("held", ["--steps-after-success", "6"])):
        zoo("collect", "--env", reach, "-n", "1", "--seed", "3", "--path", name, *extra, cwd=tmp_path)
    ended, held = (load_demos(tmp_path / name)[0] for name in ("ended", "held"))
    assert len(held.actions) == len(ended.actions) + 6 and held.success
    spec = get_algo("bc")
    assert resolve_config(spec, reach, overrides={"demo_steps_after_success": 6}).demo_steps_after_success == 6
    assert resolve_config(spec, reach).demo_steps_after_success == 0
    for bad in (-1, True, 2.5):
        with pytest.raises(ZooError, match="demo_steps_after_success"):
            resolve_config(spec, reach, overrides={"demo_steps_after_success": bad})
