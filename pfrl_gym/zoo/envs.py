"""Envs of a run: the id check, the training env an algorithm takes, the evaluation env and its seeds.

Training and evaluation envs are made from one :class:`EnvSetup`, so they share the
env kwargs of the config and ``--env-kwargs`` (rl-zoo gives its eval env only the
command-line kwargs) and the same wrappers: the raw env for SB3 algorithms,
``ActionChunkWrapper(InstructionWrapper(env), chunk_size)`` for the chunked policies.
"""

from __future__ import annotations

import difflib
import functools
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import gymnasium as gym
from stable_baselines3.common.env_util import make_vec_env
from stable_baselines3.common.vec_env import VecEnv

from pfrl_gym.envs.metaworld import task_variations
from pfrl_gym.wrappers import ActionChunkWrapper, InstructionWrapper
from pfrl_gym.zoo.algos import AlgoSpec
from pfrl_gym.zoo.errors import ZooError

__all__ = [
    "DEFAULT_EVAL_EPISODES",
    "EVAL_SEED_BASE",
    "EnvSetup",
    "check_env_id",
    "evaluation_seeds",
    "make_training_env",
]

DEFAULT_EVAL_EPISODES = 20
"""Evaluation episodes of an env without indexed task variations when ``--eval-episodes`` is not given."""
EVAL_SEED_BASE = 1_000_000
"""Reset seed of evaluation episode 0 of such envs: far from the demo seeds (0, 1, ...) and the rollout seeds."""


def check_env_id(env_id: str) -> None:
    """:class:`ZooError` naming the closest registered id when ``env_id`` is not registered."""
    if env_id in gym.registry:
        return
    ids = list(gym.registry)
    suffix = [name for name in ids if name.lower().endswith("/" + env_id.lower())]
    close = suffix or difflib.get_close_matches(env_id, ids, n=1, cutoff=0.6)
    hint = (
        f"did you mean {close[0]!r}?" if close else "pfrl-gym ids start with 'pfrl_gym/', e.g. 'pfrl_gym/PointReach-v0'"
    )
    raise ZooError(f"unknown env {env_id!r}; {hint}")


@dataclass(frozen=True)
class EnvSetup:
    """One env as an algorithm acts in it.

    :param env_id: registered Gymnasium id.
    :param env_kwargs: ``gym.make`` keyword arguments (the run's config plus ``--env-kwargs``).
    :param chunk_size: ``H`` for ``ActionChunkWrapper(InstructionWrapper(env), H)``; ``None``: the raw env.
    :param execute_steps: :class:`ActionChunkWrapper`'s receding horizon (``None``: whole chunks).
    :param temporal_ensemble: :class:`ActionChunkWrapper`'s ACT ensembling ``m`` (``None``: none).
    """

    env_id: str
    env_kwargs: dict[str, Any] = field(default_factory=dict)
    chunk_size: int | None = None
    execute_steps: int | None = None
    temporal_ensemble: float | None = None

    def make(self, render_mode: str | None = None) -> gym.Env:
        """A fresh env (``render_mode="rgb_array"`` for videos)."""
        kwargs = dict(self.env_kwargs)
        if render_mode is not None:
            kwargs["render_mode"] = render_mode
        try:
            env = gym.make(self.env_id, **kwargs)
        except TypeError as error:
            raise ZooError(f"cannot make {self.env_id} with env kwargs {kwargs}: {error}; fix --env-kwargs") from error
        if self.chunk_size is None:
            return env
        try:
            return ActionChunkWrapper(
                InstructionWrapper(env), self.chunk_size, execute_steps=self.execute_steps,
                temporal_ensemble=self.temporal_ensemble,
            )  # fmt: skip
        except ValueError as error:
            env.close()
            raise ZooError(f"{error}; fix execute_steps / temporal_ensemble in the config or -params") from error


def make_training_env(
    spec: AlgoSpec, setup: EnvSetup, n_envs: int, seed: int, monitor_dir: Path, resume: bool = False
) -> tuple[VecEnv | str, dict[str, Any]]:
    """What ``spec``'s constructor takes as ``env``, and the env arguments it takes besides.

    ``"vec_env"`` algorithms get ``n_envs`` copies in a DummyVecEnv, each in a ``Monitor``
    writing ``<monitor_dir>/<rank>.monitor.csv`` (appended to on ``resume``); ``"env_id"``
    algorithms get the id, with ``chunk_size`` and ``env_kwargs`` to build their own rollout envs.
    """
    if spec.env_input == "env_id":
        return setup.env_id, {"chunk_size": setup.chunk_size or 1, "env_kwargs": dict(setup.env_kwargs)}
    vec_env = make_vec_env(
        functools.partial(_make_env, setup),
        n_envs=n_envs,
        seed=seed,
        monitor_dir=str(monitor_dir),
        monitor_kwargs={"override_existing": not resume},
    )
    return vec_env, {}


def _make_env(setup: EnvSetup, **_: Any) -> gym.Env:
    return setup.make()


def evaluation_seeds(env: gym.Env, n_episodes: int | None = None) -> list[int]:
    """Reset seeds of the evaluation episodes.

    Envs with indexed task variations (Meta-World: 50) follow Meta-World's protocol:
    episode ``k`` resets with ``seed=k``, i.e. variation ``k``, so the default
    ``n_episodes=None`` runs each variation once. Other envs use ``n_episodes``
    (default :data:`DEFAULT_EVAL_EPISODES`) held-out seeds from :data:`EVAL_SEED_BASE` on.
    """
    try:
        variations: int | None = task_variations(env)
    except ValueError:
        variations = None
    if n_episodes is not None and n_episodes < 1:
        raise ZooError(f"--eval-episodes must be >= 1, got {n_episodes}")
    if variations is not None:
        return list(range(variations if n_episodes is None else n_episodes))
    return [EVAL_SEED_BASE + k for k in range(DEFAULT_EVAL_EPISODES if n_episodes is None else n_episodes)]
