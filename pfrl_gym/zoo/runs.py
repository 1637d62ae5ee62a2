"""The run folder, rl-zoo's layout: ``<log folder>/<algo>/<EnvName>_<k>/``.

::

    logs/pf_awr/pfrl_gym-PointReach-v0_1/
        pfrl_gym-PointReach-v0.zip          final model
        best_model.zip                      best evaluation so far
        rl_model_<N>_steps.{zip,json}       checkpoints (pfrl_gym.zoo.checkpoints)
        0.monitor.csv                       training episodes (algorithms trained on a VecEnv)
        progress.csv, events.out.tfevents.* logger records (CSV and TensorBoard)
        evaluations.npz                     evaluation history
        demos/                              auto-collected demonstrations (Minari)
        pfrl_gym-PointReach-v0/
            config.yml  args.yml  command.txt   exact hyperparameters, flags and command

``<EnvName>`` is rl-zoo's name of the env id (``/`` becomes ``-``), so rl-zoo's
``get_model_path`` and ``get_saved_hyperparams`` read these folders too.
"""

from __future__ import annotations

import contextlib
import os
import sys
import time
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field, fields
from pathlib import Path
from typing import Any

import yaml
from huggingface_sb3 import EnvironmentName
from rl_zoo3.utils import get_latest_run_id

from pfrl_gym.zoo.config import RunConfig
from pfrl_gym.zoo.errors import ZooError

__all__ = ["Run", "TrainOptions", "new_run"]

CONFIG_FILE = "config.yml"
ARGS_FILE = "args.yml"
COMMAND_FILE = "command.txt"


@dataclass
class TrainOptions:
    """The flags of ``pfrl-zoo train`` (saved as ``args.yml``; ``--resume`` reads them back).

    :param algo: ``--algo``.
    :param env_id: ``--env``.
    :param n_timesteps: ``-n``; ``-1`` keeps the config's ``n_timesteps``.
    :param log_folder: ``-f``.
    :param seed: ``--seed``; ``-1`` draws one (saved).
    :param tensorboard_log: ``--tensorboard-log``; ``""`` puts the events in the run folder.
    :param eval_freq: ``--eval-freq`` timesteps between evaluations; ``<= 0`` evaluates never.
    :param eval_episodes: ``--eval-episodes``; ``None``: each task variation once (Meta-World), else 20.
    :param save_freq: ``--save-freq`` timesteps between checkpoints; ``<= 0`` saves none.
    :param hyperparams: ``-params`` overrides.
    :param conf_file: ``-conf``.
    :param env_kwargs: ``--env-kwargs``.
    :param keep_checkpoints: ``--keep-checkpoints``: complete checkpoints kept (the newest; ``None``: all).
    :param progress: ``-P`` / ``--no-progress``; ``None``: a bar when stderr is a terminal.
    :param dataset: ``--dataset``.
    :param demos: ``--demos``.
    :param demo_noise: ``--demo-noise``.
    :param pretrained: ``--pretrained``.
    :param device: ``--device``.
    :param verbose: ``--verbose``.
    """

    algo: str
    env_id: str
    n_timesteps: int = -1
    log_folder: str = "logs"
    seed: int = -1
    tensorboard_log: str = ""
    eval_freq: int = 25_000
    eval_episodes: int | None = None
    save_freq: int = -1
    hyperparams: dict[str, Any] = field(default_factory=dict)
    conf_file: str | None = None
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    keep_checkpoints: int | None = 3
    progress: bool | None = None
    dataset: str | None = None
    demos: int | None = None
    demo_noise: float | None = None
    pretrained: str | None = None
    device: str = "auto"
    verbose: int = 1

    @classmethod
    def from_dict(cls, data: dict[str, Any]) -> TrainOptions:
        known = {f.name for f in fields(cls)}
        return cls(**{key: value for key, value in data.items() if key in known})


@dataclass
class Run:
    """A run folder and what it was started with."""

    path: Path
    options: TrainOptions
    config: RunConfig

    @property
    def env_name(self) -> str:
        return str(EnvironmentName(self.options.env_id))

    @property
    def params_dir(self) -> Path:
        return self.path / self.env_name

    @property
    def model_path(self) -> Path:
        """The final model."""
        return self.path / f"{self.env_name}.zip"

    @property
    def best_model_path(self) -> Path:
        return self.path / "best_model.zip"

    @property
    def demos_path(self) -> Path:
        return self.path / "demos"

    def model_file(self, which: str = "final") -> Path:
        """``final``, ``best`` or ``last-checkpoint`` model of the run (:class:`ZooError` if absent)."""
        from pfrl_gym.zoo.checkpoints import latest_checkpoint

        if which == "final":
            path = self.model_path
        elif which == "best":
            path = self.best_model_path
        elif which == "last-checkpoint":
            checkpoint = latest_checkpoint(self.path)
            path = checkpoint.model_path if checkpoint is not None else self.path / "rl_model_<N>_steps.zip"
        else:
            raise ZooError(f"unknown model choice {which!r}; use final, best or last-checkpoint")
        if not path.is_file():
            hint = {
                "final": "the run has not finished: use --load last-checkpoint or resume it with --resume",
                "best": "the run never evaluated (--eval-freq)",
                "last-checkpoint": "the run saved no checkpoint (--save-freq)",
            }[which]
            raise ZooError(f"no {which} model in {self.path} ({path.name}); {hint}")
        return path

    def save_metadata(self, resumed: bool = False) -> None:
        """Write ``config.yml``, ``args.yml`` and ``command.txt`` (a resumed run appends its command)."""
        self.params_dir.mkdir(parents=True, exist_ok=True)
        try:
            (self.params_dir / CONFIG_FILE).write_text(yaml.safe_dump(self.config.to_dict(), sort_keys=True))
            (self.params_dir / ARGS_FILE).write_text(yaml.safe_dump(asdict(self.options), sort_keys=True))
        except yaml.representer.RepresenterError as error:
            raise ZooError(
                f"a hyperparameter value cannot be saved as YAML ({error}); use numbers, strings, lists"
            ) from error
        command = " ".join(getattr(sys, "orig_argv", [sys.executable, *sys.argv]))
        with (self.params_dir / COMMAND_FILE).open("a" if resumed else "w") as file:
            file.write(command + "\n")

    @classmethod
    def load(cls, path: str | os.PathLike) -> Run:
        """The run in folder ``path`` (:class:`ZooError` if it is not one)."""
        path = Path(path)
        args_files = sorted(path.glob(f"*/{ARGS_FILE}"))
        if not path.is_dir() or not args_files:
            raise ZooError(
                f"{path} is not a pfrl-zoo run folder (no <EnvName>/{ARGS_FILE}); pass logs/<algo>/<Env>_<k>"
            )
        params_dir = args_files[0].parent
        options = TrainOptions.from_dict(yaml.safe_load((params_dir / ARGS_FILE).read_text()))
        config = RunConfig.from_dict(yaml.safe_load((params_dir / CONFIG_FILE).read_text()))
        return cls(path, options, config)


LOCK_FILE = ".lock"
#: written into a run folder whose training raised: "the latest run" skips such folders
FAILED_FILE = "FAILED"


def is_failed(run_dir: str | os.PathLike) -> bool:
    """Whether the run in ``run_dir`` ended with an error (and was not resumed since)."""
    return (Path(run_dir) / FAILED_FILE).is_file()


@contextlib.contextmanager
def marked_failed_on_error(run: Run) -> Iterator[None]:
    """Write ``<run>/FAILED`` (the error) if the block raises; ``KeyboardInterrupt`` is a stop, not a failure."""
    try:
        yield
    except KeyboardInterrupt:
        raise
    except BaseException as error:
        try:
            (run.path / FAILED_FILE).write_text(f"{type(error).__name__}: {error}\n")
        except OSError:
            pass  # the folder itself is the problem; the error below says so
        raise


def clear_failure_mark(run: Run) -> None:
    (run.path / FAILED_FILE).unlink(missing_ok=True)


def latest_run_id(log_path: str | os.PathLike, env_name: str) -> int:
    """The highest ``k`` of ``<log_path>/<env_name>_<k>`` whose run did not fail (0: none)."""
    ids = []
    for path in Path(log_path).glob(f"{env_name}_*"):
        suffix = path.name[len(env_name) + 1 :]
        if suffix.isdigit() and path.is_dir() and not is_failed(path):
            ids.append(int(suffix))
    return max(ids, default=0)


def _process_alive(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except PermissionError:  # alive, owned by someone else
        return True
    return True


@contextlib.contextmanager
def run_lock(run_dir: Path) -> Iterator[None]:
    """Hold ``<run_dir>/.lock`` (the holder's pid) while a process writes the run folder.

    A second writer (two ``--resume`` of one run) fails at once with :class:`ZooError`; the
    lock of a process that died (``kill -9``) is taken over.
    """
    path = Path(run_dir) / LOCK_FILE
    for _ in range(2):
        try:
            descriptor = os.open(path, os.O_CREAT | os.O_EXCL | os.O_WRONLY)
        except FileExistsError:
            try:
                holder = int(path.read_text().strip() or 0)
                just_made = time.time() - path.stat().st_mtime < 5.0
            except (OSError, ValueError):
                holder, just_made = 0, False
            # an empty lock file that is seconds old is being written by its holder right now
            if (holder and holder != os.getpid() and _process_alive(holder)) or (not holder and just_made):
                who = f"process {holder}" if holder else "another process"
                raise ZooError(
                    f"{run_dir} is being written by {who} (its {LOCK_FILE}); wait for that run to end "
                    f"or stop it, then retry"
                ) from None
            path.unlink(missing_ok=True)  # stale: its process is gone
            continue
        with os.fdopen(descriptor, "w") as file:
            file.write(str(os.getpid()))
        break
    else:
        raise ZooError(f"cannot take {path}: another process keeps creating it")
    try:
        yield
    finally:
        path.unlink(missing_ok=True)


def new_run(options: TrainOptions, config: RunConfig) -> Run:
    """Create ``<log folder>/<algo>/<EnvName>_<k>`` with the next free ``k`` and save its metadata."""
    log_path = Path(options.log_folder) / options.algo
    env_name = EnvironmentName(options.env_id)
    while True:
        path = log_path / f"{env_name}_{get_latest_run_id(str(log_path), env_name) + 1}"
        try:
            path.mkdir(parents=True)
            break
        except FileExistsError:
            continue  # another process took this number
    run = Run(path, options, config)
    run.save_metadata()
    return run
