"""Writing run-folder files so that a run killed mid-write never leaves a half-written one."""

from __future__ import annotations

import os
from collections.abc import Callable
from pathlib import Path

__all__ = ["replace_atomically"]


def replace_atomically(write: Callable[[Path], object], path: Path) -> None:
    """``write(tmp_path)``, fsync it, then rename onto ``path`` (and fsync the folder).

    A reader (a resumed run, a report) then sees either the old file or the new one, whenever the
    writer was killed.
    """
    tmp = path.with_name(f".{path.stem}.tmp{path.suffix}")
    write(tmp)
    with tmp.open("rb+") as file:
        os.fsync(file.fileno())
    os.replace(tmp, path)
    directory = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(directory)
    finally:
        os.close(directory)
