"""Where, when and from what a number was made: command, commit, machine, date and load."""

from __future__ import annotations

import datetime as _dt
import os
import platform
import subprocess
import sys
from pathlib import Path

__all__ = ["git_commit", "machine", "provenance"]


def git_commit(cwd: str | os.PathLike | None = None) -> str:
    """Short hash of ``HEAD`` of the repository at ``cwd`` (``-dirty`` with uncommitted changes), or ``unknown``."""
    where = Path(cwd) if cwd is not None else Path.cwd()
    try:
        out = subprocess.run(
            ["git", "rev-parse", "--short", "HEAD"], cwd=where, capture_output=True, text=True, check=True
        )
        dirty = subprocess.run(
            ["git", "status", "--porcelain", "--untracked-files=no"], cwd=where, capture_output=True, text=True
        )
    except (OSError, subprocess.CalledProcessError):
        return "unknown"
    return out.stdout.strip() + ("-dirty" if dirty.stdout.strip() else "")


def machine() -> str:
    """Platform, processor, CPU count and torch build with its thread count."""
    import torch

    return (
        f"{platform.platform()}, {platform.processor() or platform.machine()}, {os.cpu_count()} CPUs, "
        f"torch {torch.__version__} ({torch.get_num_threads()} threads)"
    )


def provenance(command: str | None = None, cwd: str | os.PathLike | None = None) -> str:
    """A markdown list saying how, where and when the numbers that follow were made.

    :param command: the command line (default: this process's ``python <script> <args>``).
    :param cwd: a folder inside the repository whose commit is reported.
    """
    if command is None:
        command = "python " + " ".join([os.path.relpath(sys.argv[0])] + sys.argv[1:])
    load = ", ".join(f"{x:.2f}" for x in os.getloadavg())
    return "\n".join(
        [
            f"- command: `{command}`",
            f"- commit: `{git_commit(cwd)}`",
            f"- machine: {machine()}",
            f"- date: {_dt.datetime.now(_dt.timezone.utc):%Y-%m-%d %H:%M} UTC; load average at the end: {load}",
        ]
    )
