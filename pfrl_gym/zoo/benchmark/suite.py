"""Benchmark suites: which tasks, seeds, budgets and arms, read from ``zoo_configs/benchmarks.yml`` or a YAML file.

An *arm* is one line of the protocol (the same demonstrations and budgets for all):

===================  =============  ===========  ==============================================
arm                  algo           starts from  what it answers
===================  =============  ===========  ==============================================
``bc``               bc             scratch      offline baseline
``pf_awr``           pf_awr         scratch      offline PF-RL (eq. offline_awbc)
``bc_grpo``          grpo           ``bc``       online baseline (both protocols)
``bc_pf_grpo``       pf_grpo        ``bc``       controlled: the progress advantage alone
``pf_awr_pf_grpo``   pf_grpo        ``pf_awr``   the paper's protocol (PF-AWR -> PF-GRPO)
``pf_awr_online``    pf_awr_online  ``pf_awr``   conservative online PF-RL (issue #10)
``ppo_dense``        ppo            scratch      reference: PPO on the env's hand-shaped reward
``progress_heads``   --             ``bc``       VOC of the field, the scalar and readout heads
===================  =============  ===========  ==============================================

Offline arms train ``offline_steps`` gradient steps, online arms (and ``ppo_dense``)
``online_steps`` env steps. Hyperparameters are the algorithms' zoo configs for the task,
overridden per arm by the suite's ``hyperparams``.
"""

from __future__ import annotations

import hashlib
import json
import os
from collections.abc import Mapping
from dataclasses import asdict, dataclass, field, replace
from pathlib import Path
from typing import Any, Literal

import yaml

from pfrl_gym.data.demos import is_count
from pfrl_gym.zoo.config import DEMO_COLLECTION_KEYS, config_dir
from pfrl_gym.zoo.errors import ZooError

__all__ = ["ARMS", "Arm", "FIELDS_ADDED_LATER", "Suite", "SUITES_FILE", "list_suites", "load_suite"]

SUITES_FILE = "benchmarks.yml"
#: run config fields added after benchmark records were first fingerprinted, with their defaults: a
#: record made before one existed carries the hash without it (Suite.accepted_fingerprints)
FIELDS_ADDED_LATER: dict[str, Any] = {"demo_steps_after_success": 0}

Stage = Literal["offline", "online", "reference", "progress"]


@dataclass(frozen=True)
class Arm:
    """One arm of the protocol.

    :param name: the arm's key (folder name, CSV value).
    :param algo: the ``pfrl-zoo`` algorithm it trains (``None``: not a training run).
    :param parent: the arm whose final model it starts from.
    :param stage: ``offline`` (gradient steps), ``online`` / ``reference`` (env steps) or ``progress``.
    :param label: its name in tables and plots.
    """

    name: str
    algo: str | None
    parent: str | None
    stage: Stage
    label: str


ARMS: dict[str, Arm] = {
    arm.name: arm
    for arm in (
        Arm("bc", "bc", None, "offline", "BC"),
        Arm("pf_awr", "pf_awr", None, "offline", "PF-AWR"),
        Arm("bc_grpo", "grpo", "bc", "online", "BC → GRPO"),
        Arm("bc_pf_grpo", "pf_grpo", "bc", "online", "BC → PF-GRPO"),
        Arm("pf_awr_pf_grpo", "pf_grpo", "pf_awr", "online", "PF-AWR → PF-GRPO"),
        Arm("pf_awr_online", "pf_awr_online", "pf_awr", "online", "PF-AWR → online PF-AWR"),
        Arm("ppo_dense", "ppo", None, "reference", "PPO (env reward)"),
        Arm("progress_heads", None, "bc", "progress", "progress heads"),
    )
}

#: pairs ``(PF-RL arm, its baseline)`` the summary compares, with what the pair measures
COMPARISONS: tuple[tuple[str, str, str], ...] = (
    ("pf_awr", "bc", "offline: PF-AWR vs BC"),
    ("bc_pf_grpo", "bc_grpo", "online, same BC start: PF-GRPO vs GRPO"),
    ("pf_awr_pf_grpo", "bc_grpo", "paper protocol: PF-AWR → PF-GRPO vs BC → GRPO"),
    ("pf_awr_online", "bc_grpo", "conservative online PF-AWR vs BC → GRPO"),
    ("pf_awr_online", "pf_awr_pf_grpo", "online PF-AWR vs PF-GRPO (both from PF-AWR)"),
)


@dataclass(frozen=True)
class Suite:
    """A benchmark suite (one entry of ``benchmarks.yml``).

    :param name: the suite's name (its output folder ``benchmarks/<name>/``).
    :param tasks: env ids, each trained on its own (a multi-task env id such as
        ``pfrl_gym/MetaWorld-MT10-v3`` is one task here: one policy on all of its tasks).
    :param seeds: training seeds of every (task, arm).
    :param arms: arms to run (keys of :data:`ARMS`; parents are added).
    :param demos: scripted-expert episodes per env id (a multi-task env's consecutive reset seeds
        cycle through its tasks, so 100 demos of MT10 are 10 per task).
    :param demo_noise: their action-noise std (failures are wanted), or ``{task: std}`` where the
        experts' tolerance differs (ALOHA insertion fails every time at 0.2, transfer-cube rarely at 0.3).
    :param demo_steps_after_success: expert steps recorded past each demo's first success (0: the
        episode ends there). The suite collects the demonstrations once per task and every arm learns
        from them, so this, ``demos`` and ``demo_noise`` are suite keys: an arm's ``hyperparams`` may
        not set the zoo's demo-collection keys, which its runs would ignore.
    :param offline_steps: gradient steps of the offline arms.
    :param online_steps: env steps of the online arms and ``ppo_dense``.
    :param eval_episodes: evaluation episodes (``None``: each Meta-World variation once, 20 otherwise).
    :param curve_points: evaluations during an online run (the learning curve).
    :param hyperparams: per-arm overrides of the zoo config (``{arm: {key: value}}``).
    :param env_kwargs: ``gym.make`` kwargs of every env of the suite.
    :param ablations: also train the paper's loss ablations in ``progress_heads`` (``w/o td``, ...).
    :param heldout_episodes: noise-free expert episodes the progress heads are scored on.
    :param reach_level: the success the report's fine-tuning table counts env steps to (issue #16's 0.8;
        a suite whose starts are above it sets a higher one).
    :param description: one paragraph for the report.
    """

    name: str
    tasks: tuple[str, ...]
    seeds: tuple[int, ...] = (0, 1, 2)
    arms: tuple[str, ...] = tuple(ARMS)
    demos: int = 10
    demo_noise: float | Mapping[str, float] = 0.3
    demo_steps_after_success: int = 0
    offline_steps: int = 3000
    online_steps: int = 100_000
    eval_episodes: int | None = None
    curve_points: int = 4
    hyperparams: Mapping[str, Mapping[str, Any]] = field(default_factory=dict)
    env_kwargs: Mapping[str, Any] = field(default_factory=dict)
    ablations: bool = False
    heldout_episodes: int = 5
    reach_level: float = 0.8
    description: str = ""

    def __post_init__(self) -> None:
        unknown = [arm for arm in self.arms if arm not in ARMS]
        if unknown:
            raise ZooError(f"suite {self.name!r}: unknown arm(s) {unknown}; choose from {', '.join(ARMS)}")
        if not self.tasks:
            raise ZooError(f"suite {self.name!r} has no tasks")
        if not self.seeds:
            raise ZooError(f"suite {self.name!r} has no seeds")
        arms = list(self.arms)
        for name in list(arms):  # every parent runs first, even when not asked for
            parent = ARMS[name].parent
            while parent is not None and parent not in arms:
                arms.insert(0, parent)
                parent = ARMS[parent].parent
        object.__setattr__(self, "arms", tuple(a for a in ARMS if a in arms))
        object.__setattr__(self, "tasks", tuple(self.tasks))
        object.__setattr__(self, "seeds", tuple(int(s) for s in self.seeds))
        for task in self.tasks:
            self.noise_for(task)  # a per-task mapping must cover every task
        bad_overrides = [arm for arm in self.hyperparams if arm not in ARMS]
        if bad_overrides:
            raise ZooError(f"suite {self.name!r}: hyperparams for unknown arm(s) {bad_overrides}")
        for arm, overrides in self.hyperparams.items():
            # a suite's runs learn from the suite's demonstrations, never their own
            if ignored := sorted(set(overrides) & set(DEMO_COLLECTION_KEYS)):
                raise ZooError(
                    f"suite {self.name!r}: hyperparams of {arm} set {', '.join(ignored)}, but every arm learns from "
                    "the demonstrations the suite collects once per task, so its runs would ignore them; set the "
                    "suite's demos / demo_noise / demo_steps_after_success instead"
                )
        if not is_count(self.demo_steps_after_success):
            raise ZooError(
                f"suite {self.name!r}: demo_steps_after_success must be an int >= 0, "
                f"got {self.demo_steps_after_success!r}"
            )
        if not 0.0 < float(self.reach_level) <= 1.0:
            raise ZooError(f"suite {self.name!r}: reach_level is a success rate in (0, 1], got {self.reach_level}")
        for key in ("demos", "offline_steps", "online_steps", "curve_points"):
            if int(getattr(self, key)) < 1:
                raise ZooError(f"suite {self.name!r}: {key} must be >= 1, got {getattr(self, key)}")

    def with_overrides(self, seeds: int | None = None, budget: int | None = None) -> Suite:
        """The suite with ``--seeds K`` (seeds ``0..K-1``) and ``--budget STEPS`` (online env steps)."""
        changes: dict[str, Any] = {}
        if seeds is not None:
            changes["seeds"] = tuple(range(seeds))
        if budget is not None:
            changes["online_steps"] = int(budget)
        data = {**asdict(self), **changes}
        return Suite(**data)

    def noise_for(self, task: str) -> float:
        """The demonstrations' action noise of ``task``."""
        if isinstance(self.demo_noise, Mapping):
            if task not in self.demo_noise:
                raise ZooError(f"suite {self.name!r}: demo_noise has no entry for {task}; add one")
            return float(self.demo_noise[task])
        return float(self.demo_noise)

    def arm_hyperparams(self, arm: str) -> dict[str, Any]:
        return dict(self.hyperparams.get(arm, {}))

    def zoo_config(self, arm: str, task: str, legacy: bool = False) -> dict[str, Any] | None:
        """What the arm's run reads from ``zoo_configs/<algo>.yml`` for ``task``, after the suite's overrides.

        Part of the fingerprint, so a changed zoo default reruns the runs it changes (``n_timesteps``
        is left out: the suite sets the budget; so is ``n_workers``, which gives the same episodes
        for any value). ``legacy``: also without the fields of :data:`FIELDS_ADDED_LATER` that are
        at their default, as the config read before those fields existed.
        """
        algo = ARMS[arm].algo
        if algo is None:
            return None
        from pfrl_gym.zoo.algos import get_algo
        from pfrl_gym.zoo.config import resolve_config

        try:
            config = resolve_config(get_algo(algo), task, overrides=self.arm_hyperparams(arm)).to_dict()
        except ZooError as error:  # the run itself fails with this message, reported like any failed run
            return {"error": str(error)}
        for key in ("n_timesteps", "source"):
            config.pop(key)
        config.get("hyperparams", {}).pop("n_workers", None)
        if legacy:
            for key, default in FIELDS_ADDED_LATER.items():
                if config.get(key) == default:
                    config.pop(key)
        return config

    def with_seeds_of(self, other: Suite) -> Suite:
        """This suite over its own seeds and ``other``'s (sorted): the finished runs of both are its runs."""
        return replace(self, seeds=tuple(sorted(set(self.seeds) | set(other.seeds))))

    def accepted_fingerprints(self, arm: str, task: str) -> frozenset[str]:
        """The fingerprints a finished record of (task, arm) may carry and still count: the current
        one, and its ``legacy`` form (:meth:`fingerprint`) for records made before a field of
        :data:`FIELDS_ADDED_LATER` existed (at its default the run is the same)."""
        return frozenset({self.fingerprint(arm, task), self.fingerprint(arm, task, legacy=True)})

    def fingerprint(self, arm: str, task: str, legacy: bool = False) -> str:
        """Hash of everything one (task, arm) run depends on: a changed suite reruns what it changed.

        ``legacy``: the hash as it was before the zoo config fields of :data:`FIELDS_ADDED_LATER`
        existed (those fields at their default left out, here and in the parent's hash).
        """
        return self._hash(arm, task, legacy=legacy, as_written=True)

    def run_fingerprint(self, arm: str, task: str) -> str:
        """Hash of what the (task, arm) run does, whatever way its suite spells it.

        :meth:`fingerprint` also hashes the suite's ``hyperparams`` as written, although for an arm
        that trains an algorithm they are already resolved into its zoo config: a suite that restates
        a zoo default gets another fingerprint for the same run. Here they count only through the
        resolved config (and as written for the arms without an algorithm, whose hyperparameters
        reach no zoo config), here and in the parents. Two suites with equal run fingerprints for an
        arm train it identically from identical demonstrations (:func:`~pfrl_gym.zoo.benchmark.runner.adopt_runs`).
        """
        return self._hash(arm, task, legacy=False, as_written=False)

    def _hash(self, arm: str, task: str, legacy: bool, as_written: bool) -> str:
        parent = ARMS[arm].parent
        demos: list[Any] = [self.demos, self.noise_for(task)]
        if self.demo_steps_after_success:  # only when set, so records made before the key existed keep their hashes
            demos.append(self.demo_steps_after_success)
        relevant = {
            "task": task,
            "arm": arm,
            "demos": demos,
            "steps": self.offline_steps if ARMS[arm].stage == "offline" else self.online_steps,
            "offline_steps": self.offline_steps,
            "eval": [self.eval_episodes, self.curve_points],
            "hyperparams": self.arm_hyperparams(arm) if as_written or ARMS[arm].algo is None else None,
            "zoo_config": self.zoo_config(arm, task, legacy),
            "env_kwargs": dict(self.env_kwargs),
            "ablations": self.ablations if arm == "progress_heads" else None,
            "parent": self._hash(parent, task, legacy, as_written) if parent else None,
        }
        return hashlib.sha256(json.dumps(relevant, sort_keys=True, default=str).encode()).hexdigest()[:16]


def _suites_path() -> Path:
    return config_dir() / SUITES_FILE


def _read(path: Path) -> dict[str, Any]:
    try:
        data = yaml.safe_load(path.read_text())
    except yaml.YAMLError as error:
        raise ZooError(f"{path} is not valid YAML ({error})") from error
    if not isinstance(data, dict):
        raise ZooError(f"{path} must map suite names to suites")
    return data


def list_suites() -> list[str]:
    """Names of the suites in ``zoo_configs/benchmarks.yml``."""
    return list(_read(_suites_path()))


def load_suite(name_or_path: str | os.PathLike) -> Suite:
    """A suite by name (``zoo_configs/benchmarks.yml``) or a YAML file holding one suite (or one named entry).

    A file may hold the suite's keys directly (its name is the file's stem) or ``{name: {keys}}``.
    """
    path = Path(name_or_path)
    if path.suffix in (".yml", ".yaml"):
        if not path.is_file():
            raise ZooError(f"--suite {name_or_path}: no such file")
        data = _read(path)
        if "tasks" in data:
            name, entry = path.stem, data
        elif len(data) == 1:
            ((name, entry),) = data.items()
        else:
            raise ZooError(f"{path} holds several suites ({', '.join(data)}); keep one per file")
    else:
        suites = _read(_suites_path())
        if str(name_or_path) not in suites:
            raise ZooError(f"unknown suite {name_or_path!r}; choose one of {', '.join(suites)} or pass a YAML path")
        name, entry = str(name_or_path), suites[str(name_or_path)]
    if not isinstance(entry, dict):
        raise ZooError(f"suite {name!r} must be a mapping of its keys")
    known = set(Suite.__dataclass_fields__) - {"name"}
    unknown = sorted(set(entry) - known)
    if unknown:
        raise ZooError(f"suite {name!r}: unknown key(s) {unknown}; valid keys are {sorted(known)}")
    return Suite(name=name, **entry)
