"""pfrl-zoo benchmark: suites, fingerprints, verdicts, and the smoke suite end to end (run, report, resume, failure)."""

from __future__ import annotations

import csv
import json
from dataclasses import replace

import numpy as np
import pytest

from pfrl_gym.zoo.benchmark.report import verdict
from pfrl_gym.zoo.benchmark.runs import RunKey, run_dir
from pfrl_gym.zoo.benchmark.suite import Suite, list_suites, load_suite
from pfrl_gym.zoo.cli import main
from pfrl_gym.zoo.errors import ZooError


def test_the_issue_suites_are_defined_and_valid():
    names = list_suites()
    for name in ("smoke", "mw-dev", "aloha", "mt10"):
        assert name in names
        suite = load_suite(name)
        assert suite.seeds and suite.tasks
    assert len(load_suite("mw-dev").tasks) == 4
    assert load_suite("mt10").tasks == ("pfrl_gym/MetaWorld-MT10-v3",)  # ONE policy on the ten tasks
    fine_tuning = load_suite("mw-ft")  # issue #16: >= 8 tasks, >= 20 iterations of 16k env steps, >= 6 points
    assert len(fine_tuning.tasks) >= 8 and fine_tuning.online_steps >= 320_000 and fine_tuning.curve_points >= 6
    assert {"bc_grpo", "bc_pf_grpo", "pf_awr_pf_grpo", "pf_awr_online", "ppo_dense"} <= set(fine_tuning.arms)


def test_the_independent_check_tasks_are_in_no_suite():
    kept_apart = ("coffee-push", "disassemble", "stick-pull", "bin-picking")
    for name in list_suites():
        for task in load_suite(name).tasks:
            assert not any(f"MetaWorld-{kept}-v3" in task for kept in kept_apart), (name, task)


def test_parents_are_added_and_order_follows_the_protocol():
    suite = Suite(name="s", tasks=("pfrl_gym/PointReach-v0",), arms=("pf_awr_pf_grpo", "bc_grpo"))
    assert suite.arms == ("bc", "pf_awr", "bc_grpo", "pf_awr_pf_grpo")


def test_bad_suites_are_refused_with_the_fix(tmp_path):
    with pytest.raises(ZooError, match="unknown arm"):
        Suite(name="s", tasks=("pfrl_gym/PointReach-v0",), arms=("dreamer",))
    with pytest.raises(ZooError, match="unknown suite"):
        load_suite("no-such-suite")
    with pytest.raises(ZooError, match="demo_noise has no entry for pfrl_gym/PointReach-v0"):
        Suite(name="s", tasks=("pfrl_gym/PointReach-v0",), demo_noise={"pfrl_gym/MetaWorld-reach-v3": 0.1})
    assert load_suite("aloha").noise_for("pfrl_gym/AlohaInsertion-v0") < load_suite("aloha").noise_for(
        "pfrl_gym/AlohaTransferCube-v0"
    )
    path = tmp_path / "mine.yml"
    path.write_text("tasks: [pfrl_gym/PointReach-v0]\nsedes: [0]\n")
    with pytest.raises(ZooError, match="unknown key.*sedes"):
        load_suite(path)
    path.write_text("tasks: [pfrl_gym/PointReach-v0]\nseeds: [3, 4]\n")
    assert load_suite(path).seeds == (3, 4) and load_suite(path).name == "mine"
    # the suite collects the demos every arm learns from: an arm's own demo keys would be ignored
    with pytest.raises(ZooError, match="hyperparams of bc set demo_steps_after_success.*suite's demos"):
        Suite(name="s", tasks=("pfrl_gym/PointReach-v0",), hyperparams={"bc": {"demo_steps_after_success": 100}})
    with pytest.raises(ZooError, match="demo_steps_after_success must be an int >= 0"):
        Suite(name="s", tasks=("pfrl_gym/PointReach-v0",), demo_steps_after_success=-1)


def test_the_demo_hold_is_a_suite_key_that_reaches_the_demos_and_the_fingerprint(tmp_path):
    from pfrl_gym.data.demos import dataset_summary, load_demos
    from pfrl_gym.zoo.benchmark.runner import collect_suite_demos
    from pfrl_gym.zoo.benchmark.runs import demos_dir

    # Meta-World: its envs keep running past a success when asked (PointReach's do not)
    suite = replace(load_suite("smoke"), tasks=("pfrl_gym/MetaWorld-reach-v3",), demos=2, demo_noise=0.0)
    held = replace(suite, demo_steps_after_success=7)
    task = suite.tasks[0]
    assert held.fingerprint("bc", task) != suite.fingerprint("bc", task)
    assert replace(suite, demo_steps_after_success=0).fingerprint("bc", task) == suite.fingerprint("bc", task)
    collect_suite_demos(suite, tmp_path / "plain", verbose=0)
    collect_suite_demos(held, tmp_path / "held", verbose=0)
    plain_demos = load_demos(demos_dir(tmp_path / "plain", task))
    held_demos = load_demos(demos_dir(tmp_path / "held", task))
    assert dataset_summary(demos_dir(tmp_path / "held", task))["steps_after_success"] == 7
    assert all(p.success and h.success for p, h in zip(plain_demos, held_demos, strict=True))
    assert [len(h.actions) for h in held_demos] == [len(p.actions) + 7 for p in plain_demos]
    # demos of other env keywords are not reused: relative positions lengthen every observation
    relative = replace(suite, env_kwargs={"relative_positions": True})
    collect_suite_demos(relative, tmp_path / "plain", verbose=0)
    assert dataset_summary(demos_dir(tmp_path / "plain", task))["env_kwargs"] == {"relative_positions": True}
    relative_demos = load_demos(demos_dir(tmp_path / "plain", task))
    assert relative_demos[0].observations.shape[1] > plain_demos[0].observations.shape[1]


def test_fingerprints_change_with_what_a_run_depends_on():
    suite = load_suite("smoke")
    task = suite.tasks[0]
    longer = suite.with_overrides(budget=suite.online_steps * 2)
    assert longer.fingerprint("bc", task) == suite.fingerprint("bc", task)  # offline arms: gradient steps
    assert longer.fingerprint("bc_grpo", task) != suite.fingerprint("bc_grpo", task)
    more_seeds = suite.with_overrides(seeds=3)
    assert more_seeds.seeds == (0, 1, 2)
    assert more_seeds.fingerprint("bc_grpo", task) == suite.fingerprint("bc_grpo", task)


def test_a_changed_zoo_default_changes_the_fingerprint(tmp_path, monkeypatch):
    import shutil

    from pfrl_gym.zoo import config

    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="s", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0,))
    before = {arm: suite.fingerprint(arm, task) for arm in ("bc", "bc_grpo")}
    shutil.copytree(config.config_dir(), tmp_path / "zoo_configs")
    grpo = tmp_path / "zoo_configs" / "grpo.yml"
    grpo.write_text(grpo.read_text().replace("learning_rate: !!float 1e-4", "learning_rate: !!float 3e-5"))
    monkeypatch.setattr(config, "config_dir", lambda: tmp_path / "zoo_configs")
    assert suite.fingerprint("bc", task) == before["bc"]
    assert suite.fingerprint("bc_grpo", task) != before["bc_grpo"]


def test_auto_workers_resolve_to_the_runs_share_and_leave_the_fingerprint_alone(tmp_path, monkeypatch):
    import shutil

    from pfrl_gym.zoo import config
    from pfrl_gym.zoo.algos import get_algo
    from pfrl_gym.zoo.benchmark.runs import _with_workers

    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="s", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0,))
    key = RunKey(task, "bc_grpo", 0)
    assert _with_workers(suite, key, 2) == {}  # PointReach's config keeps the in-process default
    before = suite.fingerprint("bc_grpo", task)
    shutil.copytree(config.config_dir(), tmp_path / "zoo_configs")
    grpo = tmp_path / "zoo_configs" / "grpo.yml"
    grpo.write_text(grpo.read_text().replace("n_timesteps: 20000\n", "n_timesteps: 20000\n  n_workers: auto\n", 1))
    monkeypatch.setattr(config, "config_dir", lambda: tmp_path / "zoo_configs")
    assert config.resolve_config(get_algo("grpo"), task).hyperparams["n_workers"] == "auto"
    assert _with_workers(suite, key, 2) == {"n_workers": 2}
    assert _with_workers(suite, RunKey(task, "bc", 0), 2) == {}  # no group envs
    assert suite.fingerprint("bc_grpo", task) == before  # the same episodes for any worker count


def test_a_record_made_before_a_config_field_existed_still_counts(tmp_path):
    from pfrl_gym.zoo.benchmark.runner import finished_records

    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="s", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0,))
    assert suite.zoo_config("bc", task)["demo_steps_after_success"] == 0
    assert "demo_steps_after_success" not in suite.zoo_config("bc", task, legacy=True)
    legacy = suite.fingerprint("bc_grpo", task, legacy=True)
    assert legacy != suite.fingerprint("bc_grpo", task)
    assert suite.accepted_fingerprints("bc_grpo", task) == {legacy, suite.fingerprint("bc_grpo", task)}
    for arm, fingerprint in (("bc", suite.fingerprint("bc", task)), ("bc_grpo", legacy), ("bc_grpo", "other")):
        folder = run_dir(tmp_path, RunKey(task, arm, 0))
        folder.mkdir(parents=True, exist_ok=True)
        (folder / "result.json").write_text(json.dumps({"fingerprint": fingerprint, "success": 0.5}))
        kept = finished_records(suite, tmp_path)
        assert (RunKey(task, arm, 0) in kept) == (fingerprint != "other")


def test_run_fingerprints_ignore_how_a_suite_spells_a_zoo_default():
    task = "pfrl_gym/PointReach-v0"
    plain = Suite(name="a", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0,))
    lr = plain.zoo_config("bc_grpo", task)["hyperparams"]["learning_rate"]
    restated = replace(plain, name="b", hyperparams={"bc_grpo": {"learning_rate": lr}})
    changed = replace(plain, name="c", hyperparams={"bc_grpo": {"learning_rate": lr / 2}})
    assert restated.fingerprint("bc_grpo", task) != plain.fingerprint("bc_grpo", task)  # as written
    assert restated.run_fingerprint("bc_grpo", task) == plain.run_fingerprint("bc_grpo", task)
    assert changed.run_fingerprint("bc_grpo", task) != plain.run_fingerprint("bc_grpo", task)
    bc_changed = replace(plain, hyperparams={"bc": {"learning_rate": 1e-3}})
    assert bc_changed.run_fingerprint("bc_grpo", task) != plain.run_fingerprint("bc_grpo", task)  # its parent


def _write_result(out, suite, key, **fields):
    folder = run_dir(out, key)
    folder.mkdir(parents=True, exist_ok=True)
    record = {"fingerprint": suite.fingerprint(key.arm, key.task), "success": 0.5, **fields}
    (folder / "result.json").write_text(json.dumps(record))


def test_adopt_runs_takes_the_same_runs_with_their_parents_and_nothing_else(tmp_path):
    from pfrl_gym.zoo.benchmark.runner import adopt_runs, finished_records

    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="dest", tasks=(task,), arms=("bc", "bc_grpo", "bc_pf_grpo"), seeds=(0, 1))
    lr = suite.zoo_config("bc_grpo", task)["hyperparams"]["learning_rate"]
    source = replace(
        suite, name="src", hyperparams={"bc_grpo": {"learning_rate": lr}, "bc_pf_grpo": {"lambda_prog": 0.5}}
    )
    src, dest = tmp_path / "src", tmp_path / "dest"
    for seed in (0, 1):
        for arm in source.arms:
            _write_result(src, source, RunKey(task, arm, seed), run_path=f"/runs/{arm}{seed}")
    (run_dir(src, RunKey(task, "bc_grpo", 1)) / "result.json").write_text(json.dumps({"fingerprint": "stale"}))
    _write_result(dest, suite, RunKey(task, "bc", 1), run_path="/elsewhere/bc1", success=0.9)
    outcome = adopt_runs(suite, dest, source, src)
    assert set(outcome.adopted) == {RunKey(task, "bc", 0), RunKey(task, "bc_grpo", 0)}
    assert "run fingerprint differs" in outcome.skipped[RunKey(task, "bc_pf_grpo", 0)]  # lambda_prog changed
    assert "already has" in outcome.skipped[RunKey(task, "bc", 1)]
    assert RunKey(task, "bc_grpo", 1) not in outcome.adopted  # stale in its own suite
    records = finished_records(suite, dest)
    copied = records[RunKey(task, "bc_grpo", 0)]
    assert copied["fingerprint"] == suite.fingerprint("bc_grpo", task)
    assert copied["adopted_from"]["suite"] == "src" and copied["run_path"] == "/runs/bc_grpo0"
    assert records[RunKey(task, "bc", 1)]["success"] == 0.9  # kept without replace

    _write_result(src, source, RunKey(task, "bc_grpo", 1), run_path="/runs/bc_grpo1")
    _write_result(dest, suite, RunKey(task, "bc_grpo", 1), run_path="/elsewhere/grpo1")
    replaced = adopt_runs(suite, dest, source, src, replace=True)
    assert RunKey(task, "bc", 1) in replaced.adopted and RunKey(task, "bc_grpo", 1) in replaced.adopted
    assert finished_records(suite, dest)[RunKey(task, "bc", 1)]["run_path"] == "/runs/bc1"
    with pytest.raises(ValueError, match="is the destination"):
        adopt_runs(suite, src, source, src)


def test_a_child_is_adopted_onto_a_reproduction_of_its_parent_and_not_onto_another_run(tmp_path):
    from pfrl_gym.zoo.benchmark.runner import adopt_runs

    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="dest", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0, 1))
    source = replace(suite, name="src")
    src, dest = tmp_path / "src", tmp_path / "dest"
    for seed in (0, 1):
        _write_result(src, source, RunKey(task, "bc", seed), run_path=f"/src/bc{seed}", success=0.5)
        _write_result(src, source, RunKey(task, "bc_grpo", seed), run_path=f"/src/grpo{seed}")
    _write_result(dest, suite, RunKey(task, "bc", 0), run_path="/rerun/bc0", success=0.5)  # the same run, rerun
    _write_result(dest, suite, RunKey(task, "bc", 1), run_path="/other/bc1", success=0.7)  # another start
    outcome = adopt_runs(suite, dest, source, src)
    assert outcome.adopted == [RunKey(task, "bc_grpo", 0)]
    assert "not the run it started from" in outcome.skipped[RunKey(task, "bc_grpo", 1)]


def test_adopt_runs_finds_the_seeds_the_source_suite_does_not_list(tmp_path):
    from pfrl_gym.zoo.benchmark.runner import adopt_runs

    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="dest", tasks=(task,), arms=("bc",), seeds=(0, 1, 2))
    source = replace(suite, name="src", seeds=(0,))  # its seeds 1-2 were run with --seeds 3
    src, dest = tmp_path / "src", tmp_path / "dest"
    for seed in (0, 1, 2):
        _write_result(src, source, RunKey(task, "bc", seed), run_path=f"/src/bc{seed}")
    outcome = adopt_runs(suite, dest, source, src)
    assert outcome.adopted == [RunKey(task, "bc", seed) for seed in (0, 1, 2)]


def test_adopting_a_parent_alone_flags_the_children_it_orphans(tmp_path):
    from pfrl_gym.zoo.benchmark.runner import adopt_runs

    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="dest", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0,))
    source = replace(suite, name="src", hyperparams={"bc_grpo": {"learning_rate": 1.0}})
    src, dest = tmp_path / "src", tmp_path / "dest"
    for arm in suite.arms:
        _write_result(src, source, RunKey(task, arm, 0), run_path=f"/runs/{arm}")
        _write_result(dest, suite, RunKey(task, arm, 0), run_path=f"/old/{arm}")
    outcome = adopt_runs(suite, dest, source, src, replace=True)
    assert outcome.adopted == [RunKey(task, "bc", 0)]
    assert outcome.orphaned == [RunKey(task, "bc_grpo", 0)]


def test_verdicts_need_a_margin_beyond_the_seed_spread():
    assert verdict(np.array([0.8, 0.8, 0.8]), np.array([0.5, 0.5, 0.5])) == "wins"
    assert verdict(np.array([0.5, 0.5, 0.5]), np.array([0.8, 0.8, 0.8])) == "loses"
    assert verdict(np.array([0.53, 0.53]), np.array([0.5, 0.5])) == "ties"  # below 0.05
    assert verdict(np.array([0.9, 0.3]), np.array([0.5, 0.5])) == "ties"  # inside the spread


def test_the_report_splits_a_multi_task_env_by_task(tmp_path):
    from pfrl_gym.zoo.benchmark.report import write_report

    suite = Suite(name="mt", tasks=("pfrl_gym/MetaWorld-MT10-v3", "pfrl_gym/PointReach-v0"), arms=("bc",), seeds=(0, 1))
    records = {}
    for task in suite.tasks:
        for seed in suite.seeds:
            split = {"reach-v3": 1.0 - seed, "push-v3": 0.0} if "MT10" in task else {}
            records[RunKey(task, "bc", seed)] = {
                "task": task,
                "arm": "bc",
                "seed": seed,
                "success": 0.5,
                "wall_seconds": 1.0,
                "eval_seconds": 0.5,
                "diagnostics": {},
                "curve": {"steps": [5], "success": [0.5]},
                "task_success": split,
            }
    report = write_report(suite, tmp_path, records, {}, {}, "pfrl-zoo benchmark --suite mt", 0.0).read_text()
    table = report.split("## Final success rate per task of a multi-task env")[1].split("## Training time")[0]
    assert "pfrl_gym/MetaWorld-MT10-v3: one policy per arm and seed on all 2 tasks" in table
    assert "| reach-v3 | 0.50 ± 0.50 |" in table and "| push-v3 | 0.00 ± 0.00 |" in table
    assert "PointReach" not in table  # a single-task env has no split
    rows = {(row["task"], row["seed"]): row for row in _read_csv(tmp_path / "results.csv")}
    assert json.loads(rows["pfrl_gym/MetaWorld-MT10-v3", "1"]["task_success"]) == {"reach-v3": 0.0, "push-v3": 0.0}
    assert rows["pfrl_gym/PointReach-v0", "0"]["task_success"] == ""


def test_the_fine_tuning_table_gives_start_end_drop_and_steps_to_reach(tmp_path):
    from pfrl_gym.zoo.benchmark.report import steps_to_reach, write_report

    assert steps_to_reach({"steps": [0, 10, 20], "success": [0.5, 0.8, 0.9]}, 0.8) == 10
    assert steps_to_reach({"steps": [0, 10], "success": [0.5, 0.7]}, 0.8) is None
    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="ft", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0, 1))
    curves = {0: [0.5, 0.9, 0.6], 1: [0.4, 0.6, 0.9]}  # seed 0 reaches 0.8 at 10 then falls; seed 1 at 20
    records = {}
    for seed, success in curves.items():
        common = {"task": task, "seed": seed, "wall_seconds": 1.0, "eval_seconds": 0.5, "diagnostics": {}}
        start = {"arm": "bc", "success": success[0], "curve": {"steps": [5], "success": [success[0]]}}
        records[RunKey(task, "bc", seed)] = {**common, **start}
        online = {"arm": "bc_grpo", "success": success[-1], "parent_success": success[0]}
        curve = {"steps": [0, 10, 20], "success": success}
        records[RunKey(task, "bc_grpo", seed)] = {**common, **online, "curve": curve}
    report = write_report(suite, tmp_path, records, {}, {}, "pfrl-zoo benchmark --suite ft", 0.0).read_text()
    table = report.split("## Online fine-tuning")[1].split("## Training time")[0]
    assert f"| {task} | BC → GRPO | 0.45 ± 0.05 | 0.75 ± 0.15 | +0.30 | +0.10 | 15 (2/2 seeds) |" in table
    assert "| all tasks (mean of 1 task means) | BC → GRPO | 0.45 | 0.75 | +0.30 |" in table
    other = "pfrl_gym/PointMaze-v0"  # a second task with one seed: the mean row averages task means, not runs
    records[RunKey(other, "bc_grpo", 0)] = {
        **records[RunKey(task, "bc_grpo", 0)],
        "task": other,
        "success": 0.15,
        "parent_success": 0.05,
    }
    two = Suite(name="ft", tasks=(task, other), arms=("bc", "bc_grpo"), seeds=(0, 1))
    report = write_report(two, tmp_path, records, {}, {}, "pfrl-zoo benchmark --suite ft", 0.0).read_text()
    table = report.split("## Online fine-tuning")[1].split("## Training time")[0]
    assert "| all tasks (mean of 2 task means) | BC → GRPO | 0.25 | 0.45 | +0.20 |" in table  # runs pooled: 0.55
    higher = Suite(name="ft", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0, 1), reach_level=0.9)
    report = write_report(higher, tmp_path, records, {}, {}, "pfrl-zoo benchmark --suite ft", 0.0).read_text()
    table = report.split("## Online fine-tuning")[1].split("## Training time")[0]
    assert "env steps to 0.9" in table and "| +0.30 | +0.10 | 15 (2/2 seeds) |" in table  # both get to 0.9
    with pytest.raises(ZooError, match="reach_level is a success rate"):
        Suite(name="ft", tasks=(task,), reach_level=80)


def test_the_diagnostics_table_reads_group_outcomes_and_episode_length_from_progress_csv(tmp_path):
    from pfrl_gym.zoo.benchmark.report import write_report
    from pfrl_gym.zoo.benchmark.runs import read_diagnostics

    rows = [{"rollout/uniform_groups": 0.25, "rollout/mean_episode_length": 300}, {"rollout/uniform_groups": 0.75}]
    rows.append({"rollout/uniform_groups": "", "rollout/mean_episode_length": 100})
    with (tmp_path / "progress.csv").open("w", newline="") as file:
        writer = csv.DictWriter(file, fieldnames=["rollout/uniform_groups", "rollout/mean_episode_length"])
        writer.writeheader()
        writer.writerows(rows)
    diagnostics = read_diagnostics(tmp_path)
    assert diagnostics["rollout/uniform_groups:mean"] == pytest.approx(0.5)  # empty cells are skipped
    assert diagnostics["rollout/mean_episode_length"] == 100 and diagnostics["rollout/uniform_groups"] == 0.75
    task = "pfrl_gym/PointReach-v0"
    suite = Suite(name="diag", tasks=(task,), arms=("bc", "bc_grpo"), seeds=(0,))
    common = {"task": task, "seed": 0, "wall_seconds": 1.0, "eval_seconds": 0.5, "success": 0.5}
    records = {
        RunKey(task, "bc", 0): {**common, "arm": "bc", "curve": {"steps": [5], "success": [0.5]}, "diagnostics": {}},
        RunKey(task, "bc_grpo", 0): {
            **common, "arm": "bc_grpo", "parent_success": 0.5, "diagnostics": diagnostics,
            "curve": {"steps": [0, 10], "success": [0.5, 0.5]},
        },
    }  # fmt: skip
    report = write_report(suite, tmp_path, records, {}, {}, "pfrl-zoo benchmark --suite diag", 0.0).read_text()
    table = report.split("## Online diagnostics")[1]
    assert "uniform groups (mean)" in table and "episode length (last)" in table
    assert "| 0.50 ± 0.00 |" in table and "| 100.00 ± 0.00 |" in table


def _read_csv(path):
    with path.open() as file:
        return list(csv.DictReader(file))


@pytest.fixture(scope="module")
def smoke_out(tmp_path_factory):
    """The smoke suite run once in local processes (shared by the tests that read its output)."""
    out = tmp_path_factory.mktemp("bench") / "smoke"
    assert main(["benchmark", "--suite", "smoke", "--out", str(out), "--jobs", "1"]) == 0
    return out


def test_smoke_suite_runs_every_arm_and_writes_the_report(smoke_out):
    out = smoke_out
    suite = load_suite("smoke")
    rows = _read_csv(out / "results.csv")
    assert sorted({row["arm"] for row in rows}) == sorted(suite.arms)
    for row in rows:
        if row["arm"] != "progress_heads":
            assert 0.0 <= float(row["success"]) <= 1.0
    report = (out / "results.md").read_text()
    for heading in ("## Summary", "## Final success rate", "## Training time", "## Progress signal quality"):
        assert heading in report
    assert "offline: PF-AWR vs BC" in report and "commit:" in report
    assert list(out.glob("curves_*.png")) and list(out.glob("value_*.png"))
    online = json.loads((run_dir(out, RunKey(suite.tasks[0], "bc_pf_grpo", 0)) / "result.json").read_text())
    parent = json.loads((run_dir(out, RunKey(suite.tasks[0], "bc", 0)) / "result.json").read_text())
    assert online["curve"]["steps"][0] == 0 and online["curve"]["success"][0] == parent["success"]
    assert online["steps"] >= suite.online_steps
    heads = json.loads((run_dir(out, RunKey(suite.tasks[0], "progress_heads", 0)) / "result.json").read_text())
    assert set(heads["scores"]) == {
        "progress field",
        "direct scalar",
        "MLP readout",
        "w/o td",
        "w/o step",
        "w/o con",
        "TD only",
    }


def test_a_finished_suite_is_not_redone_and_a_view_reuses_its_runs(smoke_out, capsys):
    stamps = {path: path.stat().st_mtime_ns for path in smoke_out.glob("runs/*/*/seed*/result.json")}
    capsys.readouterr()
    assert main(["benchmark", "--suite", "smoke", "--out", str(smoke_out)]) == 0
    assert f"{len(stamps)} of {len(stamps)} runs already finished" in capsys.readouterr().out
    view = smoke_out / "views" / "offline.md"
    assert (
        main(
            ["benchmark", "--suite", "smoke", "--out", str(smoke_out), "--arms", "bc", "pf_awr", "--report", str(view)]
        )
        == 0
    )
    assert "2 of 2 runs already finished" in capsys.readouterr().out
    assert {row["arm"] for row in _read_csv(view.with_suffix(".csv"))} == {"bc", "pf_awr"}
    assert list(view.parent.glob("offline_curves_*.png"))
    assert stamps == {path: path.stat().st_mtime_ns for path in smoke_out.glob("runs/*/*/seed*/result.json")}


def test_a_run_of_some_arms_keeps_the_whole_suite_in_its_default_report(smoke_out, capsys):
    """``--arms`` without ``--report`` runs part of the suite; results.md still reports every finished arm."""
    arms = {row["arm"] for row in _read_csv(smoke_out / "results.csv")}
    assert {"bc", "pf_awr", "bc_pf_grpo"} <= arms
    assert main(["benchmark", "--suite", "smoke", "--out", str(smoke_out), "--arms", "bc"]) == 0
    assert "1 of 1 runs already finished" in capsys.readouterr().out
    assert {row["arm"] for row in _read_csv(smoke_out / "results.csv")} == arms
    assert main(["benchmark", "--suite", "smoke", "--out", str(smoke_out), "--arms", "bc", "--report-only"]) == 0
    assert {row["arm"] for row in _read_csv(smoke_out / "results.csv")} == arms


def test_records_without_models_are_rerun_when_a_child_needs_them(smoke_out, tmp_path, capsys):
    """A fresh checkout holds committed result.json files but no models: a child to run reruns its parent."""
    import shutil

    fresh = tmp_path / "fresh"
    for record in smoke_out.glob("runs/*/*/seed*/result.json"):
        target = fresh / record.relative_to(smoke_out)
        target.parent.mkdir(parents=True, exist_ok=True)
        if "bc_grpo" not in record.parts:
            shutil.copy(record, target)
    shutil.copytree(next(smoke_out.glob("runs/*/demos")), next(fresh.glob("runs/*")) / "demos")
    for record in fresh.glob("runs/*/*/seed*/result.json"):  # point the copies at folders that do not exist
        data = json.loads(record.read_text())
        record.write_text(json.dumps({**data, "run_path": str(tmp_path / "gone" / data["arm"])}))
    capsys.readouterr()
    assert main(["benchmark", "--suite", "smoke", "--out", str(fresh), "--arms", "bc", "bc_grpo"]) == 0
    out = capsys.readouterr().out
    assert "bc seed 0 has a record but no model" in out and "done pfrl_gym/PointReach-v0 bc_grpo seed 0" in out
    assert json.loads((run_dir(fresh, RunKey("pfrl_gym/PointReach-v0", "bc", 0)) / "result.json").read_text())[
        "run_path"
    ].startswith(str(fresh))


def test_report_only_runs_nothing_and_lists_the_missing_runs(smoke_out):
    stamps = {path: path.stat().st_mtime_ns for path in smoke_out.glob("runs/*/*/seed*/result.json")}
    view = smoke_out / "views" / "two_seeds.md"
    args = ["benchmark", "--suite", "smoke", "--out", str(smoke_out), "--seeds", "2", "--report", str(view)]
    assert main([*args, "--report-only"]) == 0
    report = view.read_text()
    assert "seed 1: not run yet" in report and "seed 0: not run yet" not in report
    assert stamps == {path: path.stat().st_mtime_ns for path in smoke_out.glob("runs/*/*/seed*/result.json")}
    assert not list(smoke_out.glob("runs/*/*/seed1"))


def test_the_smoke_suite_on_ray_gives_the_local_results(smoke_out, tmp_path):
    pytest.importorskip("ray")
    out = tmp_path / "smoke-ray"
    assert main(["benchmark", "--suite", "smoke", "--out", str(out), "--ray"]) == 0

    def outcomes(folder):
        return {(r["task"], r["arm"], r["seed"]): r["success"] for r in _read_csv(folder / "results.csv")}

    assert outcomes(out) == outcomes(smoke_out)
    key = RunKey(load_suite("smoke").tasks[0], "progress_heads", 0)
    local_heads = json.loads((run_dir(smoke_out, key) / "result.json").read_text())["scores"]
    ray_heads = json.loads((run_dir(out, key) / "result.json").read_text())["scores"]
    assert ray_heads == local_heads


def test_a_failed_run_is_reported_its_children_skipped_and_the_rest_finish(tmp_path, capsys):
    path = tmp_path / "broken.yml"
    path.write_text(
        "tasks: [pfrl_gym/PointReach-v0]\nseeds: [0]\narms: [bc_grpo, pf_awr]\ndemos: 6\ndemo_noise: 1.0\n"
        "offline_steps: 20\nonline_steps: 100\neval_episodes: 2\ncurve_points: 1\n"
        "hyperparams: {bc: {not_a_pfawr_argument: 1}}\n"
    )
    out = tmp_path / "broken"
    assert main(["benchmark", "--suite", str(path), "--out", str(out)]) == 1
    printed = capsys.readouterr().out
    assert "FAILED pfrl_gym/PointReach-v0 bc seed 0" in printed and "not_a_pfawr_argument" in printed
    report = (out / "results.md").read_text()
    assert "skipped pfrl_gym/PointReach-v0 bc_grpo seed 0" in report
    assert (run_dir(out, RunKey("pfrl_gym/PointReach-v0", "bc", 0)) / "error.txt").is_file()
    assert [row["arm"] for row in _read_csv(out / "results.csv")] == ["pf_awr"]
