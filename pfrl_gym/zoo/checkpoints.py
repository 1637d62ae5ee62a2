"""Checkpoints and resuming: a killed run continues from its last checkpoint, logs included.

A checkpoint at ``N`` timesteps is ``rl_model_<N>_steps.zip`` (rl-zoo's name), the replay
buffer beside it for off-policy algorithms (``rl_model_replay_buffer_<N>_steps.pkl``), and
last, ``rl_model_<N>_steps.json``: the timestep count and the number of lines of every CSV
log of the run once the log row of step ``N`` is written. The algorithms call their callbacks
before they log a step, so the ``.json`` waits for the next callback call (or the end of
training): counted earlier, a resume would cut the checkpoint step's own row. Only a
checkpoint with its ``.json`` is complete, and every file is written under a temporary name,
flushed to disk (fsync) and renamed, so a kill at any point leaves the previous checkpoint
usable. Only the newest ``keep`` complete checkpoints are kept (``--keep-checkpoints``).
Beside the model, ``rl_model_rng_<N>_steps.pt`` holds the global random generators (torch,
numpy, Python) at the save, so a resumed run draws what the uninterrupted run would have
drawn (PF-GRPO's resumed rows equal an uninterrupted run's, time columns aside).

Resuming (:func:`restore_logs`) cuts every CSV log back to its checkpointed length and
drops evaluations after the checkpoint; the run's logger then appends to ``progress.csv``
and purges TensorBoard events from the checkpoint step on, so the resumed run's records
continue the killed run's without a gap or a duplicate.
"""

from __future__ import annotations

import json
import random
import sys
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.logger import (
    CSVOutputFormat,
    HumanOutputFormat,
    KVWriter,
    Logger,
    TensorBoardOutputFormat,
)
from torch.utils.tensorboard import SummaryWriter

from pfrl_gym.zoo.evaluation import EVALUATIONS_FILE, load_evaluations
from pfrl_gym.zoo.files import replace_atomically

__all__ = [
    "DEFAULT_KEEP_CHECKPOINTS",
    "Checkpoint",
    "CheckpointCallback",
    "complete_checkpoints",
    "latest_checkpoint",
    "make_run_logger",
    "prune_checkpoints",
    "restore_logs",
]

PROGRESS_FILE = "progress.csv"
_PREFIX = "rl_model"
#: complete checkpoints a run keeps by default (``--keep-checkpoints``); the final and best models are apart
DEFAULT_KEEP_CHECKPOINTS = 3


@dataclass(frozen=True)
class Checkpoint:
    """A complete checkpoint of a run."""

    run_dir: Path
    num_timesteps: int
    log_lines: dict[str, int]

    @property
    def model_path(self) -> Path:
        return self.run_dir / f"{_PREFIX}_{self.num_timesteps}_steps.zip"

    @property
    def replay_buffer_path(self) -> Path:
        return self.run_dir / f"{_PREFIX}_replay_buffer_{self.num_timesteps}_steps.pkl"

    @property
    def state_path(self) -> Path:
        return self.run_dir / f"{_PREFIX}_{self.num_timesteps}_steps.json"

    @property
    def rng_path(self) -> Path:
        """The global random generators' states when the model was saved (exact continuation)."""
        return self.run_dir / f"{_PREFIX}_rng_{self.num_timesteps}_steps.pt"

    def restore_rng(self) -> bool:
        """Put torch's, numpy's and Python's global generators back as they were at the save; False if unsaved."""
        if not self.rng_path.is_file():
            return False
        state = torch.load(self.rng_path, weights_only=False)  # our own file: numpy / random states are tuples
        torch.set_rng_state(state["torch"])
        np.random.set_state(state["numpy"])
        random.setstate(state["python"])
        return True


def _save_rng(path: Path) -> None:
    torch.save({"torch": torch.get_rng_state(), "numpy": np.random.get_state(), "python": random.getstate()}, path)


def _csv_logs(run_dir: Path) -> list[Path]:
    return sorted(run_dir.glob("*.csv"))


def _count_lines(path: Path) -> int:
    with path.open("rb") as file:
        return sum(1 for _ in file)


class CheckpointCallback(BaseCallback):
    """Save a complete checkpoint every ``save_freq`` timesteps (counted on ``model.num_timesteps``).

    :param run_dir: the run folder.
    :param save_freq: timesteps between checkpoints.
    :param keep_replay_buffers: how many of the newest replay buffers to keep (they can be large).
    :param keep: how many of the newest complete checkpoints to keep (``None``: all).
    """

    def __init__(
        self,
        run_dir: Path,
        save_freq: int,
        keep_replay_buffers: int = 1,
        verbose: int = 1,
        keep: int | None = DEFAULT_KEEP_CHECKPOINTS,
    ):
        super().__init__(verbose)
        if save_freq < 1:
            raise ValueError(f"save_freq must be >= 1 timestep, got {save_freq}")
        if keep is not None and keep < 1:
            raise ValueError(f"keep must be >= 1 checkpoint (or None for all), got {keep}")
        self.run_dir = Path(run_dir)
        self.save_freq = int(save_freq)
        self.keep_replay_buffers = int(keep_replay_buffers)
        self.keep = keep
        self._next_save = 0
        self._pending: int | None = None  # a saved model whose .json waits for its step's log row

    def _on_training_start(self) -> None:
        self._next_save = (self.num_timesteps // self.save_freq + 1) * self.save_freq

    def _on_step(self) -> bool:
        self.complete_pending()
        if self.num_timesteps >= self._next_save:
            self.save()
            self._next_save = (self.num_timesteps // self.save_freq + 1) * self.save_freq
        return True

    def _on_training_end(self) -> None:
        self.complete_pending()

    def save(self) -> Checkpoint:
        """Write the model (and replay buffer) of the current timestep; the ``.json`` follows in
        :meth:`complete_pending`, once the step's log row is written."""
        self.complete_pending()
        checkpoint = Checkpoint(self.run_dir, self.num_timesteps, {})
        replace_atomically(self.model.save, checkpoint.model_path)
        replace_atomically(_save_rng, checkpoint.rng_path)
        if getattr(self.model, "replay_buffer", None) is not None:
            replace_atomically(self.model.save_replay_buffer, checkpoint.replay_buffer_path)
        self._pending = checkpoint.num_timesteps
        if self.verbose:
            print(f"checkpoint: {checkpoint.model_path}", flush=True)
        return checkpoint

    def complete_pending(self) -> Checkpoint | None:
        """Write the ``.json`` of the saved model waiting for it (the logs now hold its step's row)."""
        if self._pending is None:
            return None
        checkpoint = Checkpoint(
            self.run_dir, self._pending, {path.name: _count_lines(path) for path in _csv_logs(self.run_dir)}
        )
        self._pending = None
        state = {"num_timesteps": checkpoint.num_timesteps, "log_lines": checkpoint.log_lines}
        replace_atomically(lambda tmp: tmp.write_text(json.dumps(state, indent=1)), checkpoint.state_path)
        self._prune_replay_buffers()
        if self.keep is not None:
            prune_checkpoints(self.run_dir, self.keep)
        return checkpoint

    def _prune_replay_buffers(self) -> None:
        buffers = sorted(self.run_dir.glob(f"{_PREFIX}_replay_buffer_*_steps.pkl"), key=_steps_of)
        for path in buffers[: -self.keep_replay_buffers]:
            path.unlink()


def _steps_of(path: Path) -> int:
    return int(path.name.split("_")[-2])


def complete_checkpoints(run_dir: Path, problems: list[str] | None = None) -> list[Checkpoint]:
    """The run's complete checkpoints, newest first.

    A ``.json`` that does not parse, or whose model is missing, is skipped; ``problems`` (if
    given) receives one line per skipped file saying why.
    """
    complete = []
    for state_path in Path(run_dir).glob(f"{_PREFIX}_*_steps.json"):
        try:
            state = json.loads(state_path.read_text())
            checkpoint = Checkpoint(Path(run_dir), int(state["num_timesteps"]), dict(state["log_lines"]))
        except (OSError, ValueError, KeyError, TypeError) as error:
            if problems is not None:
                problems.append(f"{state_path.name} is not a readable checkpoint record ({error})")
            continue
        if checkpoint.model_path.is_file():
            complete.append(checkpoint)
        elif problems is not None:
            problems.append(f"{state_path.name} has no model ({checkpoint.model_path.name})")
    return sorted(complete, key=lambda c: c.num_timesteps, reverse=True)


def latest_checkpoint(run_dir: Path) -> Checkpoint | None:
    """The run's newest complete checkpoint, ``None`` if it has none."""
    complete = complete_checkpoints(run_dir)
    return complete[0] if complete else None


def prune_checkpoints(run_dir: Path, keep: int) -> None:
    """Delete all but the newest ``keep`` complete checkpoints (model, record, replay buffer)."""
    for checkpoint in complete_checkpoints(run_dir)[keep:]:
        files = (checkpoint.state_path, checkpoint.model_path, checkpoint.replay_buffer_path, checkpoint.rng_path)
        for path in files:
            path.unlink(missing_ok=True)


def restore_logs(checkpoint: Checkpoint) -> None:
    """Cut the run's CSV logs and evaluation history back to ``checkpoint`` (before resuming it)."""
    for path in _csv_logs(checkpoint.run_dir):
        lines = checkpoint.log_lines.get(path.name)
        if lines is None:
            path.unlink()  # created after the checkpoint
            continue
        with path.open("rb") as file:
            kept = b"".join(line for _, line in zip(range(lines), file, strict=False))
        path.write_bytes(kept)
    if (checkpoint.run_dir / EVALUATIONS_FILE).is_file():
        history = load_evaluations(checkpoint.run_dir, up_to=checkpoint.num_timesteps)
        np.savez(checkpoint.run_dir / EVALUATIONS_FILE, **history)


class _AppendingCSVOutputFormat(CSVOutputFormat):
    """SB3's CSV writer, continuing the rows already in the file (a resumed run's ``progress.csv``)."""

    def __init__(self, filename: str):
        previous = Path(filename).read_text() if Path(filename).is_file() else ""
        super().__init__(filename)
        if previous:
            self.file.write(previous)
            self.file.flush()
            self.keys = previous.splitlines()[0].split(self.separator)


class _PurgingTensorBoardOutputFormat(TensorBoardOutputFormat):
    """SB3's TensorBoard writer that hides the events at steps ``>= purge_step`` already in ``folder``."""

    def __init__(self, folder: str, purge_step: int):
        super().__init__(folder)
        self.writer.close()
        self.writer = SummaryWriter(log_dir=folder, purge_step=purge_step)


def make_run_logger(run_dir: Path, tensorboard_dir: Path, verbose: int, resume_step: int | None = None) -> Logger:
    """The run's SB3 logger: stdout (``verbose >= 1``), ``<run_dir>/progress.csv`` and TensorBoard events.

    :param resume_step: the checkpoint a resumed run continues from; ``None`` for a new run.
    """
    tensorboard_dir.mkdir(parents=True, exist_ok=True)
    formats: list[KVWriter] = [HumanOutputFormat(sys.stdout)] if verbose >= 1 else []
    if resume_step is None:
        formats += [CSVOutputFormat(str(run_dir / PROGRESS_FILE)), TensorBoardOutputFormat(str(tensorboard_dir))]
    else:
        formats += [
            _AppendingCSVOutputFormat(str(run_dir / PROGRESS_FILE)),
            _PurgingTensorBoardOutputFormat(str(tensorboard_dir), resume_step),
        ]
    return Logger(folder=str(run_dir), output_formats=formats)
