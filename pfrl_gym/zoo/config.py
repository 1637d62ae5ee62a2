"""Hyperparameters of a run: read ``zoo_configs/<algo>.yml``, apply ``-params``, check every key.

A config file maps env ids to entries in rl-zoo's format; a key may also be a shell-style
pattern of ids (``pfrl_gym/MetaWorld-*-v3``: every Meta-World task), and ``default`` serves any
other env (:func:`config_entry_key` gives the order). An entry holds constructor arguments of the
algorithm plus the zoo-level keys of :data:`ZOO_KEYS`, which the command line consumes itself.
YAML anchors and merge keys (``<<: *base``) share values between entries. Values as rl-zoo reads
them: ``lin_<x>`` for a linear schedule of ``learning_rate``/``clip_range``, and ``policy_kwargs``
either a mapping or an rl-zoo string such as ``"dict(net_arch=[64, 64])"``.

Every key is checked against the algorithm's constructor, so a typo is an error
naming the closest valid key, never a silently ignored setting.
"""

from __future__ import annotations

import difflib
import fnmatch
import inspect
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field
from pathlib import Path
from typing import Any

import torch as th
import yaml
from rl_zoo3.utils import SimpleLinearSchedule
from stable_baselines3.common.utils import ConstantSchedule

from pfrl_gym.data.demos import is_count
from pfrl_gym.zoo.algos import AlgoSpec
from pfrl_gym.zoo.errors import ZooError

__all__ = [
    "CONFIG_DIR_VARIABLE",
    "DEMO_COLLECTION_KEYS",
    "RunConfig",
    "ZOO_KEYS",
    "config_dir",
    "config_entry_key",
    "constructor_keys",
    "model_kwargs",
    "resolve_config",
]

CONFIG_DIR_VARIABLE = "PFRL_ZOO_CONFIGS"
"""Environment variable naming the directory of ``<algo>.yml`` files (default: the repo's ``zoo_configs/``)."""

ZOO_KEYS: dict[str, str] = {
    "n_timesteps": "training budget: env steps (online) or gradient steps (offline algorithms)",
    "n_envs": "parallel training envs (algorithms that take a VecEnv)",
    "env_kwargs": "keyword arguments of gym.make, for the training AND the evaluation envs",
    "chunk_size": "H, env steps per action chunk (chunked algorithms)",
    "execute_steps": "receding horizon: env steps run per chunk, 1..H (offline chunked algorithms; default H)",
    "temporal_ensemble": "ACT temporal ensembling weight m >= 0: one env step per query (offline chunked algorithms)",
    "n_demos": "expert episodes to collect when neither --dataset nor --demos is given (algorithms with a dataset)",
    "demo_noise": "std of the expert's Gaussian action noise for those demos",
    "demo_steps_after_success": "expert steps recorded past each demo's first success (the expert holding the goal)",
}
#: the zoo keys with which a run collects its own demonstrations (ignored when it is given a dataset)
DEMO_COLLECTION_KEYS = ("n_demos", "demo_noise", "demo_steps_after_success")

# set by the command line, never by a config
_RESERVED = ("self", "env", "tensorboard_log", "verbose", "seed", "device", "_init_setup_model")
_RESERVED_FLAGS = {
    "tensorboard_log": "--tensorboard-log",
    "verbose": "--verbose",
    "seed": "--seed",
    "device": "--device",
}
# constructor arguments the command line derives from the zoo keys (algorithms that build their own envs)
_ENV_ARGS = ("chunk_size", "env_kwargs")
_SCHEDULE_KEYS = ("learning_rate", "clip_range", "clip_range_vf")
_DEFAULT_KEY = "default"


def config_dir() -> Path:
    """Where ``<algo>.yml`` files live: ``$PFRL_ZOO_CONFIGS``, else ``zoo_configs/`` beside the package."""
    configured = os.environ.get(CONFIG_DIR_VARIABLE)
    return Path(configured) if configured else Path(__file__).resolve().parents[2] / "zoo_configs"


def _config_path(spec: AlgoSpec, conf_file: str | os.PathLike | None) -> Path:
    path = Path(conf_file) if conf_file is not None else config_dir() / f"{spec.name}.yml"
    if not path.is_file():
        where = "-conf" if conf_file is not None else f"the zoo configs (set ${CONFIG_DIR_VARIABLE} or pass -conf)"
        raise ZooError(f"no hyperparameter file {path} (from {where}); pass -conf FILE.yml with an entry for the env")
    return path


def _read_table(path: Path) -> dict[str, dict[str, Any]]:
    try:
        table = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ZooError(f"{path} is not valid YAML ({str(error).splitlines()[0]}); fix the file") from error
    if not isinstance(table, dict) or not all(isinstance(entry, dict) for entry in table.values()):
        raise ZooError(f"{path} must map env ids (and 'default') to mappings of hyperparameters")
    return table


def config_entry_key(table: Mapping[str, Any], env_id: str) -> str | None:
    """The key of ``table`` whose entry configures ``env_id``: the id itself, else the first pattern
    (a key with ``*``, ``?`` or ``[``, matched as :func:`fnmatch.fnmatchcase` does) in file order that
    matches it, else ``default``; ``None`` when none of them is there.

    A family pattern keeps a tuned entry from silently falling back to ``default`` for a task the file
    does not name (a Meta-World task outside MT10 getting PPO's sparse-reward defaults, say).
    """
    if env_id in table:
        return env_id
    for key in table:
        if any(char in key for char in "*?[") and fnmatch.fnmatchcase(env_id, key):
            return key
    return _DEFAULT_KEY if _DEFAULT_KEY in table else None


@dataclass
class RunConfig:
    """The resolved hyperparameters of one run: what ``config.yml`` of the run holds.

    :param hyperparams: constructor arguments of the algorithm, as written in the config.
    :param n_timesteps: training budget (see :data:`ZOO_KEYS`).
    :param n_envs: training envs.
    :param env_kwargs: ``gym.make`` keyword arguments of the training and evaluation envs.
    :param chunk_size: ``H`` of chunked algorithms, ``None`` for the raw env.
    :param execute_steps: env steps run per chunk (receding horizon), ``None``: the whole chunk.
    :param temporal_ensemble: ACT's ``m`` of temporal ensembling, ``None``: none.
    :param n_demos: expert episodes to collect when no dataset is given.
    :param demo_noise: their action noise.
    :param demo_steps_after_success: steps recorded past each of those demos' first success.
    :param source: ``<file>:<entry>`` the values came from.
    """

    hyperparams: dict[str, Any]
    n_timesteps: int
    n_envs: int = 1
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    chunk_size: int | None = None
    execute_steps: int | None = None
    temporal_ensemble: float | None = None
    n_demos: int | None = None
    demo_noise: float = 0.0
    demo_steps_after_success: int = 0
    source: str = ""

    def to_dict(self) -> dict[str, Any]:
        return asdict(self)

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> RunConfig:
        return cls(**data)


def _closest(key: str, valid: list[str]) -> str:
    close = difflib.get_close_matches(key, valid, n=1)
    return f"did you mean {close[0]!r}? " if close else ""


def constructor_keys(spec: AlgoSpec) -> tuple[list[str], bool]:
    """Names a config may set for ``spec``'s constructor, and whether it also takes ``**kwargs``."""
    parameters = inspect.signature(spec.algo_class.__init__).parameters
    open_ended = any(p.kind is inspect.Parameter.VAR_KEYWORD for p in parameters.values())
    set_by_cli = {*_RESERVED, *_ENV_ARGS, *spec.fixed, spec.dataset_arg}
    names = [
        name for name, p in parameters.items() if name not in set_by_cli and p.kind is not inspect.Parameter.VAR_KEYWORD
    ]
    return names, open_ended


def _allowed_zoo_keys(spec: AlgoSpec) -> list[str]:
    keys = ["n_timesteps", "env_kwargs"]
    if spec.env_input == "vec_env":
        keys.append("n_envs")
    if spec.chunked:
        keys.append("chunk_size")
    if spec.chunked and spec.offline:
        # online algorithms count progress and log-probs in whole executed chunks
        keys += ["execute_steps", "temporal_ensemble"]
    if spec.takes_dataset:
        keys += list(DEMO_COLLECTION_KEYS)
    return keys


def _check_keys(spec: AlgoSpec, entry: Mapping[str, Any], where: str) -> None:
    names, open_ended = constructor_keys(spec)
    zoo_keys = _allowed_zoo_keys(spec)
    for key in entry:
        if key in spec.fixed:
            raise ZooError(
                f"hyperparameter {key!r} ({where}) is fixed to {spec.fixed[key]!r} by --algo {spec.name}; "
                f"remove it (or train the general algorithm, which lets you set it)"
            )
        if key in _RESERVED_FLAGS:
            raise ZooError(f"hyperparameter {key!r} ({where}) is set on the command line: use {_RESERVED_FLAGS[key]}")
        if key == spec.dataset_arg:
            raise ZooError(f"hyperparameter {key!r} ({where}) is set on the command line: use --dataset or --demos")
        if key in ZOO_KEYS and key not in zoo_keys:
            raise ZooError(f"hyperparameter {key!r} ({where}) does not apply to --algo {spec.name}; remove it")
        if key not in names and key not in zoo_keys and not open_ended:
            valid = sorted(names + zoo_keys)
            raise ZooError(
                f"unknown hyperparameter {key!r} for --algo {spec.name} ({where}); {_closest(key, valid)}"
                f"valid keys: {', '.join(valid)}"
            )


#: hyperparameters that must be > 0 whenever they are numbers (any algorithm that has them)
_POSITIVE_KEYS = frozenset(
    {
        "learning_rate", "batch_size", "n_steps", "n_epochs", "n_groups", "group_size", "pf_batch_size",
        "buffer_size", "gradient_steps_per_iteration", "episodes_per_iteration", "beta", "weight_max",
        "temperature", "target_kl", "max_grad_norm", "n_workers",
    }
)  # fmt: skip
#: int hyperparameters that also take ``"auto"`` (n_workers: one rollout worker per usable CPU)
_AUTO_KEYS = frozenset({"n_workers"})


def _check_values(spec: AlgoSpec, entry: Mapping[str, Any], where: str) -> None:
    """Types and ranges of the constructor arguments, read off the defaults of the constructor's signature.

    Run before any work (no run folder, no demos): an ``int`` default takes integers, a ``float``
    default numbers (schedule keys also ``lin_<x>``, the keys of :data:`_AUTO_KEYS` also
    ``auto``), a ``bool`` default booleans; the keys of :data:`_POSITIVE_KEYS` must be positive.
    """
    parameters = inspect.signature(spec.algo_class.__init__).parameters
    for key, value in entry.items():
        default = parameters[key].default if key in parameters else inspect.Parameter.empty
        if key in _SCHEDULE_KEYS and isinstance(value, str):
            _schedule(value, key)  # raises on anything but lin_<x>
            continue
        if key in _AUTO_KEYS and value == "auto":
            continue
        if isinstance(default, bool):
            ok = isinstance(value, bool)
        elif isinstance(default, int):
            ok = not isinstance(value, bool) and isinstance(value, int | float) and float(value).is_integer()
        elif isinstance(default, float):
            ok = not isinstance(value, bool) and isinstance(value, int | float)
        else:
            ok = True
        if not ok:
            wanted = type(default).__name__
            article = "an" if wanted == "int" else "a"
            raise ZooError(f"hyperparameter {key} ({where}) must be {article} {wanted}, got {value!r}")
        if key in _POSITIVE_KEYS and isinstance(value, int | float) and not isinstance(value, bool) and value <= 0:
            raise ZooError(f"hyperparameter {key} ({where}) must be > 0, got {value!r}")


def _plain(value: Any) -> Any:
    """A value YAML can save: tuples become lists, recursively."""
    if isinstance(value, tuple | list):
        return [_plain(item) for item in value]
    if isinstance(value, dict):
        return {key: _plain(item) for key, item in value.items()}
    return value


def _positive_int(value: Any, name: str, where: str) -> int:
    if isinstance(value, bool) or not isinstance(value, int | float) or value != int(value) or value < 1:
        raise ZooError(f"{name} must be a positive integer ({where}), got {value!r}")
    return int(value)


def resolve_config(
    spec: AlgoSpec,
    env_id: str,
    conf_file: str | os.PathLike | None = None,
    overrides: Mapping[str, Any] | None = None,
    env_kwargs: Mapping[str, Any] | None = None,
    n_timesteps: int | None = None,
) -> RunConfig:
    """The run's config: the env's entry (:func:`config_entry_key`), then ``-params``, ``--env-kwargs`` and ``-n``.

    ``--env-kwargs`` entries replace the config's entries of the same name (the others stay).

    :raises ZooError: for a missing file or entry, an unknown or fixed key, or a bad value.
    """
    path = _config_path(spec, conf_file)
    table = _read_table(path)
    key = config_entry_key(table, env_id)
    if key is None:
        raise ZooError(
            f"{path} has no entry for {env_id}, no pattern matching it and no 'default' entry; add one or pass -conf"
        )
    entry = dict(table[key])
    _check_keys(spec, entry, f"{path.name}:{key}")
    overrides = dict(overrides or {})
    _check_keys(spec, overrides, "-params")
    entry.update(overrides)
    _check_values(spec, {k: v for k, v in entry.items() if k not in ZOO_KEYS}, f"{path.name}:{key} and -params")

    merged_env_kwargs = dict(entry.pop("env_kwargs", None) or {})
    merged_env_kwargs.update(env_kwargs or {})
    where = f"{path.name}:{key}"
    if n_timesteps is not None and n_timesteps != -1:  # -1: the command line's "not given"
        if n_timesteps < 1:
            raise ZooError(f"-n must be a positive number of timesteps (or leave it out), got {n_timesteps}")
        entry["n_timesteps"] = n_timesteps
    if "n_timesteps" not in entry:
        raise ZooError(f"{where} sets no n_timesteps; add it to the entry or pass -n")
    n_timesteps_value = _positive_int(entry.pop("n_timesteps"), "n_timesteps", where)
    n_envs = _positive_int(entry.pop("n_envs", 1), "n_envs", where)
    chunk_size = entry.pop("chunk_size", 1 if spec.chunked else None)
    execute_steps = entry.pop("execute_steps", None)
    temporal_ensemble = entry.pop("temporal_ensemble", None)
    if temporal_ensemble is not None and (
        isinstance(temporal_ensemble, bool) or not isinstance(temporal_ensemble, int | float) or temporal_ensemble < 0
    ):
        raise ZooError(f"temporal_ensemble ({where}) must be a number >= 0, got {temporal_ensemble!r}")
    n_demos = entry.pop("n_demos", None)
    demo_noise = float(entry.pop("demo_noise", 0.0))
    steps_after_success = entry.pop("demo_steps_after_success", 0)
    if not is_count(steps_after_success):
        raise ZooError(f"demo_steps_after_success ({where}) must be an int >= 0, got {steps_after_success!r}")
    return RunConfig(
        hyperparams=_plain(entry),
        n_timesteps=n_timesteps_value,
        n_envs=n_envs,
        env_kwargs=_plain(merged_env_kwargs),
        chunk_size=None if chunk_size is None else _positive_int(chunk_size, "chunk_size", where),
        execute_steps=None if execute_steps is None else _positive_int(execute_steps, "execute_steps", where),
        temporal_ensemble=None if temporal_ensemble is None else float(temporal_ensemble),
        n_demos=None if n_demos is None else _positive_int(n_demos, "n_demos", where),
        demo_noise=demo_noise,
        demo_steps_after_success=steps_after_success,
        source=f"{path}:{key}",
    )


def _schedule(value: Any, key: str) -> Any:
    if isinstance(value, str):
        kind, _, initial = value.partition("_")
        if kind != "lin" or not initial:
            raise ZooError(f"{key}: {value!r} is not a schedule; write a number or 'lin_<initial value>'")
        return SimpleLinearSchedule(float(initial))
    if isinstance(value, int | float) and not isinstance(value, bool) and value >= 0:
        return ConstantSchedule(float(value))
    return value


def model_kwargs(spec: AlgoSpec, config: RunConfig) -> dict[str, Any]:
    """Constructor arguments from ``config.hyperparams``: schedules, policy kwargs and the fixed values."""
    kwargs = dict(config.hyperparams)
    for key in _SCHEDULE_KEYS:
        if key in kwargs:
            kwargs[key] = _schedule(kwargs[key], key)
    if isinstance(kwargs.get("policy_kwargs"), str):
        # rl-zoo's format, evaluated as rl-zoo evaluates it (the config is the user's own file)
        kwargs["policy_kwargs"] = eval(kwargs["policy_kwargs"], {"dict": dict, "nn": th.nn})  # noqa: S307
    if isinstance(kwargs.get("train_freq"), list):
        kwargs["train_freq"] = tuple(kwargs["train_freq"])
    kwargs.update(spec.fixed)
    return kwargs
