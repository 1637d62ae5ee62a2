"""Demonstration datasets in Minari format: collect scripted-expert episodes, load them as trajectories.

A dataset is a directory laid out as Minari lays out its local datasets
(``<dataset>/data/metadata.json`` and ``<dataset>/data/main_data.hdf5``), so
``minari.MinariDataset(path / "data")`` and, for datasets kept under Minari's root,
``minari.load_dataset(dataset_id)`` read it too. On top of the Minari fields it stores:

- per episode (HDF5 attributes of the episode group): ``seed`` (the reset seed),
  ``task``, ``instruction``, ``success``; and the per-step infos array
  ``infos["is_success"]`` (``T + 1`` entries, the first from ``reset``);
- per dataset (``metadata["pfrl_gym"]``): env id, expert name, noise, seed, episode
  and success counts.

::

    path = collect_demos("pfrl_gym/PointReach-v0", n_episodes=50, noise=0.3, path="demos/reach")
    trajectories = load_demos(path)  # list[Trajectory], ready for the Progress Field buffer
"""

from __future__ import annotations

import contextlib
import os
import shutil
import uuid
import warnings
from collections.abc import Iterator, Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import gymnasium as gym
import minari
import numpy as np
from gymnasium import spaces
from gymnasium.envs.registration import EnvSpec
from minari.data_collector.episode_buffer import EpisodeBuffer
from minari.dataset.minari_dataset import DATASET_ID_RE
from minari.dataset.minari_storage import METADATA_FILE_NAME, MinariStorage
from minari.namespace import create_namespace, list_local_namespaces
from minari.storage.datasets_root_dir import get_dataset_path

from pfrl_gym.data.trajectory import Trajectory, check_finite
from pfrl_gym.envs.experts import NoisyExpert, ScriptedExpert, make_expert

__all__ = ["collect_demos", "load_demos", "dataset_summary", "default_dataset_id", "is_count"]

DATA_FORMAT = "hdf5"
METADATA_KEY = "pfrl_gym"
_DATA_DIR = "data"
_EPISODE_KEYS = frozenset({"seed", "task", "success"})
# What a truncated or garbled dataset raises while being read (h5py: OSError/KeyError; json: ValueError).
_READ_ERRORS = (OSError, KeyError, ValueError, TypeError, AssertionError, IndexError)

DatasetRef = str | os.PathLike


def is_count(value: Any) -> bool:
    """Whether ``value`` is an int >= 0 (a bool is not: YAML's ``yes`` must not pass as 1)."""
    return isinstance(value, int) and not isinstance(value, bool) and value >= 0


def default_dataset_id(env_id: str, noise: float = 0.0) -> str:
    """Minari id used when none is given, e.g. ``pfrl_gym/PointReach-v0/expert-noise0p3-v0``."""
    env_name = env_id.split("/")[-1]
    noise_tag = "" if noise == 0 else "-noise" + f"{noise:g}".replace(".", "p").replace("+", "")
    return f"pfrl_gym/{env_name}/expert{noise_tag}-v0"


def _recollect_hint(env_id: str | None) -> str:
    env_flag = f" --env {env_id}" if env_id else ""
    return f"re-collect it with `pfrl-zoo collect{env_flag}` or pfrl_gym.data.demos.collect_demos(..., overwrite=True)"


# ---------------------------------------------------------------------------------------------------------
# collection
# ---------------------------------------------------------------------------------------------------------


def _stack(values: Sequence[Any]) -> Any:
    """Stack per-step observations/actions into arrays, keeping Dict/Tuple structure."""
    first = values[0]
    if isinstance(first, dict):
        return {key: _stack([value[key] for value in values]) for key in first}
    if isinstance(first, tuple):
        return tuple(_stack([value[i] for value in values]) for i in range(len(first)))
    return np.stack([np.asarray(value) for value in values])


def _expert_name(expert: ScriptedExpert) -> str:
    inner = expert.expert if isinstance(expert, NoisyExpert) else expert
    return type(inner).__name__


@dataclass
class _Episode:
    buffer: EpisodeBuffer
    metadata: dict[str, Any]


def _run_episode(
    env: gym.Env, expert: ScriptedExpert, episode_seed: int, episode_index: int, steps_after_success: int = 0
) -> _Episode:
    """One expert episode; the expert acts on the env's raw observations.

    With ``steps_after_success`` the env does not end episodes on success (:func:`collect_demos`
    makes it so): the episode ends that many steps after its first success step (or at the
    horizon), and its last step is marked terminated, as a success would have ended it.
    """
    observation, info = env.reset(seed=episode_seed)
    expert.reset(observation, info)
    unwrapped = env.unwrapped
    task = str(getattr(unwrapped, "task_name", env.spec.id if env.spec is not None else "task"))
    instruction = getattr(unwrapped, "instruction", None)

    observations, actions, rewards, terminations, truncations = [observation], [], [], [], []
    is_success = [bool(info.get("is_success", False))]
    first_success: int | None = None
    done = False
    while not done:
        action = np.asarray(expert.act(observation), dtype=env.action_space.dtype)
        observation, reward, terminated, truncated, info = env.step(action)
        if "is_success" not in info:
            raise ValueError(
                f"{env.spec.id if env.spec else env} does not report info['is_success'] "
                f"(episode {episode_index}); demonstrations need success labels: wrap the env so that "
                "step() sets info['is_success']."
            )
        observations.append(observation)
        actions.append(action)
        rewards.append(float(reward))
        terminations.append(bool(terminated))
        truncations.append(bool(truncated))
        is_success.append(bool(info["is_success"]))
        if first_success is None and is_success[-1]:
            first_success = len(actions)
        if steps_after_success and first_success is not None and len(actions) - first_success >= steps_after_success:
            terminations[-1], truncations[-1] = True, False
        done = terminations[-1] or truncations[-1]

    stacked_observations = _stack(observations)
    for name, array in _leaves(stacked_observations):
        if np.issubdtype(array.dtype, np.floating):
            check_finite(array, f"observations{name} of episode {episode_index} (reset seed {episode_seed})")
    buffer = EpisodeBuffer(
        seed=episode_seed,
        observations=stacked_observations,
        actions=_stack(actions),
        rewards=rewards,
        terminations=terminations,
        truncations=truncations,
        infos={"is_success": np.asarray(is_success, dtype=bool)},
    )
    metadata: dict[str, Any] = {"task": task, "success": any(is_success[1:])}
    if instruction is not None:
        metadata["instruction"] = str(instruction)
    return _Episode(buffer, metadata)


def _leaves(data: Any, prefix: str = "") -> Iterator[tuple[str, np.ndarray]]:
    if isinstance(data, dict):
        for key, value in data.items():
            yield from _leaves(value, f"{prefix}[{key!r}]")
    elif isinstance(data, tuple):
        for i, value in enumerate(data):
            yield from _leaves(value, f"{prefix}[{i}]")
    else:
        yield prefix, data


def _check_writable(directory: Path, overwrite: bool) -> None:
    """Refuse to clobber a dataset (unless ``overwrite``) or any directory that is not a dataset."""
    if not directory.exists():
        return
    is_dataset = (directory / _DATA_DIR / METADATA_FILE_NAME).exists()
    if is_dataset and not overwrite:
        raise FileExistsError(
            f"a dataset already exists at {directory}; pass overwrite=True to replace it "
            "(pfrl-zoo collect --overwrite), or choose another path/dataset_id."
        )
    if not is_dataset and (not directory.is_dir() or any(directory.iterdir())):
        raise FileExistsError(
            f"{directory} exists and is not a Minari dataset; refusing to write into it. "
            "Choose an empty or new directory."
        )


def _serialisable_spec(spec: EnvSpec | None) -> EnvSpec | None:
    """The env spec if Minari can store it as JSON (not with a callable entry point), else ``None``."""
    if spec is None:
        return None
    try:
        spec.to_json()
    except (TypeError, ValueError) as error:
        warnings.warn(
            f"the spec of {spec.id} cannot be stored ({error}); the dataset keeps its id and spaces, "
            "but minari's recover_environment() will not work.",
            stacklevel=3,
        )
        return None
    return spec


def _write_dataset(
    directory: Path,
    env: gym.Env,
    episodes: list[_Episode],
    dataset_metadata: dict[str, Any],
) -> None:
    """Write the dataset next to ``directory`` and move it in place, so a failure loses nothing saved."""
    directory.parent.mkdir(parents=True, exist_ok=True)
    staging = directory.parent / f".{directory.name}.tmp-{uuid.uuid4().hex[:8]}"
    staging.mkdir()
    try:
        storage = MinariStorage.new(
            staging / _DATA_DIR,
            observation_space=env.observation_space,
            action_space=env.action_space,
            env_spec=_serialisable_spec(env.spec),
            data_format=DATA_FORMAT,
        )
        storage.update_metadata(dataset_metadata)
        storage.update_episodes([episode.buffer for episode in episodes])
        storage.update_episode_metadata([episode.metadata for episode in episodes], range(len(episodes)))
    except BaseException:
        shutil.rmtree(staging, ignore_errors=True)
        raise
    previous = None
    if directory.exists():
        previous = directory.parent / f".{directory.name}.old-{uuid.uuid4().hex[:8]}"
        directory.rename(previous)
    try:
        staging.rename(directory)
    except BaseException:
        if previous is not None:
            previous.rename(directory)
        shutil.rmtree(staging, ignore_errors=True)
        raise
    if previous is not None:
        shutil.rmtree(previous)


def collect_demos(
    env_id: str,
    n_episodes: int,
    noise: float = 0.0,
    seed: int = 0,
    *,
    dataset_id: str | None = None,
    path: DatasetRef | None = None,
    env_kwargs: dict[str, Any] | None = None,
    expert: ScriptedExpert | None = None,
    max_episode_steps: int | None = None,
    steps_after_success: int = 0,
    overwrite: bool = False,
) -> Path:
    """Roll out a scripted expert and save its episodes as a Minari dataset.

    Episode ``i`` is reset with ``seed + i`` and its action noise is drawn from a
    generator seeded with ``seed + i`` too, so every episode can be replayed from
    its stored seed alone.

    :param env_id: a registered Gymnasium id, e.g. ``"pfrl_gym/PointReach-v0"``.
    :param n_episodes: number of episodes to collect (>= 1).
    :param noise: std of the Gaussian action noise (clipped to the action space); 0 is the clean expert.
    :param seed: reset seed of the first episode.
    :param dataset_id: Minari id; default :func:`default_dataset_id`.
    :param path: the dataset's directory; default ``<Minari root>/<dataset_id>``
        (the root is ``$MINARI_DATASETS_PATH`` or ``~/.minari/datasets``).
    :param env_kwargs: keyword arguments for ``gym.make``.
    :param expert: a :class:`~pfrl_gym.envs.experts.ScriptedExpert` to use instead of the registered
        one; it gets the same action noise.
    :param max_episode_steps: override the registered episode horizon.
    :param steps_after_success: keep the expert acting this many steps after the episode's first
        success (the env is made with ``terminate_on_success=False``), so that the demonstrations
        also show what to do at the goal: holding it. Demonstrations that end on the success step
        teach a policy nothing about the states just past it; on Meta-World reach-v3 (10 demos)
        25 such steps raised a plain MLP learner from 0.46 to 0.68 (benchmarks/imitation.md).
    :param overwrite: replace an existing dataset at the target (it is kept until the new one is written).
    :return: the dataset directory (pass it to :func:`load_demos`).
    """
    if n_episodes < 1:
        raise ValueError(f"n_episodes must be >= 1, got {n_episodes}")
    if noise < 0:
        raise ValueError(f"noise must be >= 0, got {noise}")
    if not is_count(steps_after_success):
        raise ValueError(f"steps_after_success must be a non-negative int, got {steps_after_success!r}")
    dataset_id = dataset_id or default_dataset_id(env_id, noise)
    if not DATASET_ID_RE.fullmatch(dataset_id):
        raise ValueError(
            f"dataset id {dataset_id!r} is not a valid Minari id; use the form "
            "'namespace/name-v0' (letters, digits, '-', '_' and '/')."
        )
    # absolute: Minari joins a relative path onto its datasets root a second time
    directory = Path(path).resolve() if path is not None else get_dataset_path(dataset_id)
    _check_writable(directory, overwrite)

    make_kwargs = dict(env_kwargs or {})
    if max_episode_steps is not None:
        make_kwargs["max_episode_steps"] = max_episode_steps
    if steps_after_success:
        make_kwargs["terminate_on_success"] = False
    try:
        env = gym.make(env_id, **make_kwargs)
    except TypeError as error:
        if not steps_after_success or "terminate_on_success" not in str(error):
            raise
        raise ValueError(
            f"steps_after_success={steps_after_success} needs an env that keeps running after a success "
            f"(gym.make(..., terminate_on_success=False)), and {env_id} takes no such argument: "
            "collect with steps_after_success=0"
        ) from error
    try:
        if env.spec is None or env.spec.max_episode_steps is None:
            raise ValueError(
                f"{env_id} has no episode horizon, so an expert episode might never end; pass max_episode_steps=..."
            )
        episodes = []
        for i in range(n_episodes):
            episode_seed = seed + i
            if expert is None:
                episode_expert = make_expert(env, noise=noise, seed=episode_seed)
            else:
                episode_expert = NoisyExpert(expert, env.action_space, noise, episode_seed)
            episodes.append(_run_episode(env, episode_expert, episode_seed, i, int(steps_after_success)))
        expert_name = _expert_name(episode_expert)

        num_successes = sum(bool(episode.metadata["success"]) for episode in episodes)
        dataset_metadata = {
            "dataset_id": dataset_id,
            "algorithm_name": f"scripted-expert/{expert_name}",
            "description": f"{n_episodes} {expert_name} episodes on {env_id} with action noise {noise:g}",
            "minari_version": minari.__version__,
            METADATA_KEY: {
                "env_id": env_id,
                "expert": expert_name,
                "noise": float(noise),
                "seed": int(seed),
                "num_episodes": n_episodes,
                "num_successes": num_successes,
                "steps_after_success": int(steps_after_success),
                "env_kwargs": dict(env_kwargs or {}),
            },
        }
        if path is None:
            namespace = dataset_id.rsplit("/", 1)[0] if "/" in dataset_id else None
            if namespace is not None and namespace not in list_local_namespaces():
                create_namespace(namespace)
        _write_dataset(directory, env, episodes, dataset_metadata)
    finally:
        env.close()
    return directory


# ---------------------------------------------------------------------------------------------------------
# loading
# ---------------------------------------------------------------------------------------------------------


@dataclass
class _OpenDataset:
    name: str
    data_dir: Path
    storage: MinariStorage
    metadata: dict[str, Any]
    episode_metadata: list[dict[str, Any]]

    @property
    def pfrl_metadata(self) -> dict[str, Any]:
        return self.metadata.get(METADATA_KEY, {})

    @property
    def env_id(self) -> str | None:
        return self.pfrl_metadata.get("env_id")


def _resolve(dataset: DatasetRef) -> tuple[str, Path]:
    """``(name for messages, Minari data directory)`` of a dataset path or id."""
    name = os.fspath(dataset)
    candidates = [Path(name)]
    is_id = not isinstance(dataset, os.PathLike) and DATASET_ID_RE.fullmatch(name) is not None
    if is_id:
        candidates.append(get_dataset_path(name))
    for candidate in candidates:
        if (candidate / _DATA_DIR).is_dir():
            return name, candidate / _DATA_DIR
        if (candidate / METADATA_FILE_NAME).is_file():
            return name, candidate
        if candidate.exists():
            raise ValueError(
                f"dataset {name!r}: {candidate} is not a Minari dataset "
                f"(no {_DATA_DIR}/{METADATA_FILE_NAME}); {_recollect_hint(None)}"
            )
    where = " or ".join(str(candidate) for candidate in candidates)
    raise FileNotFoundError(
        f"no demonstration dataset {name!r} (looked in {where}); collect it first with "
        "`pfrl-zoo collect` or pfrl_gym.data.demos.collect_demos(env_id, n_episodes, path=...)"
        + (", or set MINARI_DATASETS_PATH to the root that holds it." if is_id else ".")
    )


@contextlib.contextmanager
def _reading(name: str, data_dir: Path, env_id: str | None) -> Iterator[None]:
    try:
        yield
    except _READ_ERRORS as error:
        raise ValueError(
            f"dataset {name!r} at {data_dir} is corrupt or unreadable ({type(error).__name__}: {error}); "
            f"delete it and {_recollect_hint(env_id)}."
        ) from error


def _open(dataset: DatasetRef) -> _OpenDataset:
    name, data_dir = _resolve(dataset)
    with _reading(name, data_dir, env_id=None):
        env_id = MinariStorage.read_raw_metadata(data_dir).get(METADATA_KEY, {}).get("env_id")
    with _reading(name, data_dir, env_id):
        storage = MinariStorage.read(data_dir)
        metadata = storage.metadata
        episode_metadata = list(storage.get_episode_metadata(range(storage.total_episodes)))
    missing = set()
    for metadata_of_episode in episode_metadata:
        missing |= _EPISODE_KEYS - metadata_of_episode.keys()
    if METADATA_KEY not in metadata or not episode_metadata or missing:
        if not episode_metadata:
            problem = "it has no episodes"
        elif missing:
            problem = f"its episode metadata lacks {sorted(missing)}"
        else:
            problem = f"its metadata has no {METADATA_KEY!r} entry"
        raise ValueError(
            f"dataset {name!r} at {data_dir} is not a pfrl-gym demonstration dataset ({problem}); "
            f"{_recollect_hint(env_id)}."
        )
    return _OpenDataset(name, data_dir, storage, metadata, episode_metadata)


def _check_space(opened: _OpenDataset, what: str, stored: gym.Space, given: gym.Space | None) -> None:
    if given is not None and stored != given:
        raise ValueError(
            f"dataset {opened.name!r} was collected with {what} space {stored}, but {given} was given; "
            f"load it with the env it was collected on ({opened.env_id}) or {_recollect_hint(opened.env_id)} "
            "for the new space."
        )


def _step(data: Any, t: int) -> Any:
    if isinstance(data, dict):
        return {key: _step(value, t) for key, value in data.items()}
    if isinstance(data, tuple):
        return tuple(_step(value, t) for value in data)
    return data[t]


def _flatten_batch(space: gym.Space, data: Any, length: int) -> np.ndarray:
    """``(length, flatdim)`` float32: a flat Box is reshaped, other spaces go through ``spaces.flatten``."""
    if isinstance(space, spaces.Box):
        return np.asarray(data, dtype=np.float32).reshape(length, -1)
    return np.stack([spaces.flatten(space, _step(data, t)) for t in range(length)]).astype(np.float32)


def load_demos(
    dataset: DatasetRef,
    *,
    observation_space: gym.Space | None = None,
    action_space: gym.Space | None = None,
) -> list[Trajectory]:
    """Load a dataset written by :func:`collect_demos` as trajectories.

    :param dataset: the dataset directory (as returned by :func:`collect_demos`) or a Minari id
        under Minari's root.
    :param observation_space: if given, must equal the stored observation space.
    :param action_space: if given, must equal the stored action space.
    :return: one :class:`~pfrl_gym.data.trajectory.Trajectory` per episode, with ``(T + 1, D)``
        float32 observations (flattened if the space is not a Box), ``(T, A)`` actions and
        ``info = {"seed", "source": "expert", "noise"}``.
    """
    opened = _open(dataset)
    storage = opened.storage
    _check_space(opened, "observation", storage.observation_space, observation_space)
    _check_space(opened, "action", storage.action_space, action_space)
    noise = float(opened.pfrl_metadata.get("noise", 0.0))

    trajectories = []
    with _reading(opened.name, opened.data_dir, opened.env_id):
        episodes = storage.get_episodes(range(storage.total_episodes))
        for episode, episode_metadata in zip(episodes, opened.episode_metadata, strict=True):
            num_steps = len(episode["rewards"])
            instruction = episode_metadata.get("instruction")
            trajectories.append(
                Trajectory(
                    observations=_flatten_batch(storage.observation_space, episode["observations"], num_steps + 1),
                    actions=_flatten_batch(storage.action_space, episode["actions"], num_steps),
                    success=bool(episode_metadata["success"]),
                    task=str(episode_metadata["task"]),
                    instruction=None if instruction is None else str(instruction),
                    info={"seed": int(episode_metadata["seed"]), "source": "expert", "noise": noise},
                )
            )
    return trajectories


def dataset_summary(dataset: DatasetRef) -> dict[str, Any]:
    """Counts and provenance of a dataset, read from its metadata only (no observations are loaded).

    :return: ``dataset_id, path, env_id, env_kwargs, tasks, expert, noise, steps_after_success, episodes, steps,
        successes, success_rate`` and ``task_success``: ``{task: (episodes, successes)}`` in order of first
        appearance. ``env_kwargs`` (the ``gym.make`` keywords of the collection) is ``None`` for datasets written
        before it was recorded.
    """
    opened = _open(dataset)
    successes = sum(bool(metadata["success"]) for metadata in opened.episode_metadata)
    episodes = len(opened.episode_metadata)
    task_success: dict[str, tuple[int, int]] = {}
    for metadata in opened.episode_metadata:
        count, succeeded = task_success.get(str(metadata["task"]), (0, 0))
        task_success[str(metadata["task"])] = (count + 1, succeeded + bool(metadata["success"]))
    return {
        "dataset_id": opened.metadata.get("dataset_id"),
        "path": str(opened.data_dir.parent),
        "env_id": opened.env_id,
        "env_kwargs": opened.pfrl_metadata.get("env_kwargs"),
        "tasks": sorted({str(metadata["task"]) for metadata in opened.episode_metadata}),
        "expert": opened.pfrl_metadata.get("expert"),
        "noise": opened.pfrl_metadata.get("noise"),
        "steps_after_success": int(opened.pfrl_metadata.get("steps_after_success", 0)),
        "episodes": episodes,
        "steps": int(opened.metadata["total_steps"]),
        "successes": successes,
        "success_rate": successes / episodes,
        "task_success": task_success,
    }
