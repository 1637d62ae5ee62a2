"""Provenance header shared by the benchmark scripts: command, commit, machine, date, load."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
import sys
from pathlib import Path

import torch

BENCHMARK_DIR = Path(__file__).resolve().parent


def git_commit() -> str:
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"],
            cwd=BENCHMARK_DIR,
            capture_output=True,
            text=True,
            check=True,
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain"], cwd=BENCHMARK_DIR, capture_output=True, text=True
        )
        return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")
    except (OSError, subprocess.CalledProcessError):
        return "unknown"


def provenance() -> str:
    """A markdown block saying how, where and when the numbers below were made."""
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    command = "python " + " ".join([os.path.relpath(sys.argv[0])] + sys.argv[1:])
    return "\n".join(
        [
            f"- command: `{command}`",
            f"- commit: `{git_commit()}`",
            f"- machine: {platform.platform()}, {platform.processor() or platform.machine()}, "
            f"{os.cpu_count()} CPUs, torch {torch.__version__} ({torch.get_num_threads()} threads)",
            f"- date: {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC; load average at the end: {load}",
        ]
    )


def write_report(name: str, title: str, body: str) -> Path:
    path = BENCHMARK_DIR / name
    path.write_text(f"# {title}\n\n{provenance()}\n\n{body.strip()}\n")
    print(path.read_text())
    return path
