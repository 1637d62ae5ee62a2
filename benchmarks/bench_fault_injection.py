"""Kill a training run at random moments and resume it (issue #18): writes benchmarks/fault_injection.md.

    python benchmarks/bench_fault_injection.py [--kills 10] [--seed 0]

A PF-GRPO run on PointReach (small groups, a checkpoint every 800 env steps) is trained once
without interruption. The same run is then started again and SIGKILLed ``--kills`` times, each
time after a random delay (uniform in 10-50% of the uninterrupted run's wall time, so kills land
during set-up, rollouts, updates and checkpoint writes alike), and resumed with
``pfrl-zoo train --resume`` after each kill until it finishes. Checked at the end: every
``progress.csv`` row is there once, in order, and equal to the uninterrupted run's (time columns
aside); the final model and every kept checkpoint load; no lock file is left behind.
"""

from __future__ import annotations

import argparse
import csv
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
from _report import write_report  # noqa: E402

ENV = "pfrl_gym/PointReach-v0"
ENV_NAME = "pfrl_gym-PointReach-v0"
TOTAL = 8000
TRAIN = [
    "train", "--algo", "pf_grpo", "--env", ENV, "--seed", "0", "--eval-freq", "-1", "--save-freq", "800",
    "-n", str(TOTAL), "-params", "n_groups:2", "group_size:2", "pf_updates_per_iteration:2", "batch_size:64",
    "n_epochs:1", "n_demos:4", "field_warmup_updates:0", "policy_kwargs:dict(trunk='mlp',mlp_hidden=[32,32])",
]  # fmt: skip


def zoo(args: list[str], cwd: Path) -> subprocess.Popen:
    env = {**os.environ, "OMP_NUM_THREADS": "1", "PFRL_ZOO_TRACEBACK": ""}
    return subprocess.Popen(
        [sys.executable, "-m", "pfrl_gym.zoo.cli", *args], cwd=cwd, env=env,
        stdout=subprocess.DEVNULL, stderr=subprocess.PIPE, text=True,
    )  # fmt: skip


def rows(run: Path) -> list[dict[str, str]]:
    if not (run / "progress.csv").is_file():
        return []
    with (run / "progress.csv").open() as file:
        return [{k: v for k, v in row.items() if not k.startswith("time/") or k == "time/total_timesteps"}
                for row in csv.DictReader(file)]  # fmt: skip


def finished(run: Path) -> bool:
    return (run / f"{ENV_NAME}.zip").is_file()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--kills", type=int, default=10)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    rng = np.random.default_rng(args.seed)
    root = Path(tempfile.mkdtemp(prefix="fault-injection-"))
    whole, killed = (root / "logs" / "pf_grpo" / f"{ENV_NAME}_{k}" for k in (1, 2))
    start = time.perf_counter()
    assert zoo(TRAIN, root).wait() == 0, "the uninterrupted run failed"
    uninterrupted_s = time.perf_counter() - start
    from pfrl_gym.zoo.checkpoints import complete_checkpoints

    kills, log = 0, []
    process = zoo(TRAIN, root)
    while kills < args.kills:
        delay = float(rng.uniform(0.1, 0.5) * uninterrupted_s)
        try:
            code = process.wait(timeout=delay)
        except subprocess.TimeoutExpired:
            os.kill(process.pid, signal.SIGKILL)
            process.wait()
            kills += 1
            steps = [int(float(r["time/total_timesteps"])) for r in rows(killed)]
            log.append(f"| {kills} | {delay:.1f} | {steps[-1] if steps else 'none yet'} |")
        else:
            assert code == 0, f"a run failed: {process.stderr.read()}"
            if finished(killed):
                break
        if complete_checkpoints(killed) if killed.is_dir() else False:
            process = zoo(["train", "--resume", str(killed)], root)
        else:  # killed before its first checkpoint: nothing to resume, start it again
            shutil.rmtree(killed, ignore_errors=True)
            process = zoo(TRAIN, root)
    assert process.wait() == 0, f"the last run failed: {process.stderr.read()}"
    while not finished(killed):
        assert zoo(["train", "--resume", str(killed)], root).wait() == 0, "a resume failed"

    from pfrl_gym.algos.pf_grpo import PFGRPO

    steps = [int(float(r["time/total_timesteps"])) for r in rows(killed)]
    checks = {
        "every row once and in order": steps == sorted(set(steps)),
        "rows equal the uninterrupted run's (time columns aside)": rows(killed) == rows(whole),
        "no lock file left": not (killed / ".lock").exists(),
    }
    loaded = 0
    for path in [killed / f"{ENV_NAME}.zip", *(c.model_path for c in complete_checkpoints(killed))]:
        PFGRPO.load(path)
        loaded += 1
    checks[f"final model and {loaded - 1} kept checkpoints load"] = True
    body = __doc__.split("\n\n", 2)[2].strip()
    body += f"\n\nUninterrupted run: {uninterrupted_s:.0f} s, {len(rows(whole))} rows.\n\n"
    body += "| kill | after (s) | last row's step at the kill |\n|---|---|---|\n" + "\n".join(log)
    body += "\n\n" + "\n".join(f"- {name}: {'yes' if ok else 'NO'}" for name, ok in checks.items())
    write_report("fault_injection.md", "Fault injection: kill -9 and resume", body)
    if not all(checks.values()):
        raise SystemExit(1)


if __name__ == "__main__":
    main()
