"""The algorithm registry of ``pfrl-zoo``: one entry per ``--algo`` name, and nothing per algorithm elsewhere.

Each :class:`AlgoSpec` says which class trains, which constructor arguments the name
fixes (``bc`` is PF-AWR with ``beta=None``, ``grpo`` is PF-GRPO with ``lambda_prog=0``),
what the class takes as its env, whether it learns offline from a dataset (its
timesteps are then gradient steps), and which runs it may start from (``--pretrained``).

The custom algorithms are also registered into ``rl_zoo3.ALGOS`` (:func:`register_with_rl_zoo`),
so rl-zoo's own tools (``python -m rl_zoo3.enjoy``, ``rl_zoo3.utils.get_model_path``) can load them.
"""

from __future__ import annotations

import difflib
import importlib
from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType
from typing import Any, Literal

from stable_baselines3.common.base_class import BaseAlgorithm

from pfrl_gym.zoo.errors import ZooError

__all__ = ["ALGORITHMS", "AlgoSpec", "get_algo", "register_with_rl_zoo"]

EnvInput = Literal["vec_env", "env_id"]


@dataclass(frozen=True)
class AlgoSpec:
    """How ``pfrl-zoo`` builds, trains and evaluates one algorithm.

    :param name: the ``--algo`` name.
    :param class_path: ``"module:Class"``, imported on first use (the PF algorithms import torch models).
    :param summary: one line for ``--help``.
    :param fixed: constructor arguments the name fixes; a config may not set them.
    :param chunked: the policy acts on ``ActionChunkWrapper(InstructionWrapper(env), chunk_size)``
        (hyperparameter ``chunk_size``); otherwise on the raw env.
    :param env_input: ``"vec_env"``: the constructor takes a monitored SB3 VecEnv (``n_envs``
        copies); ``"env_id"``: it takes the env id and builds its own (group) rollout envs.
    :param offline: learns from a demonstration dataset only; ``learn`` timesteps are gradient steps.
    :param pretrained_from: algorithms whose runs ``--pretrained`` may start this one from
        (through ``Class.from_pretrained(path, env, **kwargs)``).
    :param dataset_arg: the constructor argument that takes a demonstration dataset (offline
        algorithms need one; others use one when given); ``None``: the algorithm takes none.
    """

    name: str
    class_path: str
    summary: str
    fixed: Mapping[str, Any] = field(default_factory=dict)
    chunked: bool = False
    env_input: EnvInput = "vec_env"
    offline: bool = False
    pretrained_from: tuple[str, ...] = ()
    dataset_arg: str | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "fixed", MappingProxyType(dict(self.fixed)))

    @property
    def algo_class(self) -> type[BaseAlgorithm]:
        """The algorithm class (imported now)."""
        module_name, class_name = self.class_path.split(":")
        try:
            module = importlib.import_module(module_name)
        except ImportError as error:
            raise ZooError(
                f"--algo {self.name} is not available: importing {module_name} failed ({error}); "
                "reinstall pfrl-gym (pip install -e .) or pick another --algo"
            ) from error
        return getattr(module, class_name)

    @property
    def takes_dataset(self) -> bool:
        return self.dataset_arg is not None

    @property
    def timestep_unit(self) -> str:
        """What one ``learn`` timestep is (for messages and ``--help``)."""
        return "gradient steps" if self.offline else "env steps"


ALGORITHMS: dict[str, AlgoSpec] = {
    spec.name: spec
    for spec in (
        AlgoSpec(
            "pf_grpo",
            "pfrl_gym.algos.pf_grpo:PFGRPO",
            "PF-GRPO: online grouped GRPO plus the progress advantage (eq. sim_advantage)",
            chunked=True,
            env_input="env_id",
            pretrained_from=("pf_awr", "bc"),
            dataset_arg="demos",
        ),
        AlgoSpec(
            "grpo",
            "pfrl_gym.algos.pf_grpo:PFGRPO",
            "GRPO baseline: PF-GRPO with lambda_prog = 0",
            fixed={"lambda_prog": 0.0},
            chunked=True,
            env_input="env_id",
            pretrained_from=("pf_awr", "bc"),
            dataset_arg="demos",
        ),
        AlgoSpec(
            "pf_awr",
            "pfrl_gym.algos.pf_awr:PFAWR",
            "PF-AWR: offline advantage-weighted imitation with the Progress Field (eq. offline_awbc)",
            chunked=True,
            offline=True,
            dataset_arg="dataset",
        ),
        AlgoSpec(
            "bc",
            "pfrl_gym.algos.pf_awr:PFAWR",
            "behaviour cloning: PF-AWR with beta = None (unweighted imitation)",
            fixed={"beta": None},
            chunked=True,
            offline=True,
            dataset_arg="dataset",
        ),
        AlgoSpec(
            "pf_awr_online",
            "pfrl_gym.algos.pf_awr:PFAWROnline",
            "online PF-AWR: collect rollouts, score them with A_prog, retrain by eq. offline_awbc (beta 1.5)",
            chunked=True,
            env_input="env_id",
            pretrained_from=("pf_awr", "bc"),
            dataset_arg="dataset",
        ),
        AlgoSpec("ppo", "stable_baselines3:PPO", "Stable-Baselines3 PPO on the raw env"),
        AlgoSpec("sac", "stable_baselines3:SAC", "Stable-Baselines3 SAC on the raw env"),
    )
}


def get_algo(name: str) -> AlgoSpec:
    """The spec of ``--algo name``; :class:`ZooError` with a close match otherwise."""
    if name in ALGORITHMS:
        return ALGORITHMS[name]
    close = difflib.get_close_matches(name.lower(), ALGORITHMS, n=1, cutoff=0.5)
    hint = f"did you mean {close[0]!r}? " if close else ""
    raise ZooError(f"unknown algo {name!r}; {hint}choose one of {', '.join(ALGORITHMS)}")


def register_with_rl_zoo() -> None:
    """Add the importable pfrl-gym algorithms to ``rl_zoo3.ALGOS`` (``ppo``/``sac`` are already there)."""
    from rl_zoo3.utils import ALGOS

    for spec in ALGORITHMS.values():
        if spec.name in ALGOS:
            continue
        try:
            ALGOS[spec.name] = spec.algo_class
        except ZooError:
            continue  # not importable in this install: rl-zoo simply does not list it
