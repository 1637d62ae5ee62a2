"""Group rollouts in worker processes: the member envs of a :class:`GroupRolloutEnv` split across ``n_workers``.

Rollouts are most of a PF-GRPO iteration's wall time on CPU, and one process steps its
envs one after another. :class:`WorkerGroupRolloutEnv` keeps everything of
:class:`~pfrl_gym.algos.groups.GroupRolloutEnv` (group seeds, masking, the policy's one
batched forward per decision step in the learner) and moves only the env steps: worker ``k``
holds a contiguous slice of the member envs and, per decision step, receives the action rows of
its active envs and returns their observations, rewards, ends, success flags and executed env
steps in one pipe round trip. Each env is reset with its group's seed wherever it lives, so the
same seed gives bit-identical episodes for any number of workers (a test checks it). On Linux,
where the learner may run on exactly ``n_workers`` CPUs, worker ``k`` is pinned to the ``k``-th
(:func:`worker_cpus`): the workers sleep while the learner samples and the scheduler tended to
wake both on one CPU.

Failure handling: a worker that raises sends its traceback and the learner raises
:class:`RolloutWorkerError` naming the worker; a worker that dies (killed, out of memory) is
detected while the learner waits for it, and the same error names its exit code. Either way the
other workers are shut down, so no process is left behind. Workers ignore SIGINT: Ctrl-C reaches
the learner, whose ``close()`` ends them; and a worker whose learner has died reads end-of-file
on its pipe and exits.

Workers build their envs from :class:`~pfrl_gym.algos.groups.MemberSpec` recipes (env id, ``gym.make`` kwargs,
instruction, chunk size), so custom envs must be importable in a fresh process: register them
in a module that ``gym.make("module:EnvId")`` imports, as for SB3's ``SubprocVecEnv``.
"""

from __future__ import annotations

import multiprocessing
import multiprocessing.connection
import os
import signal
import traceback
from collections.abc import Sequence
from types import SimpleNamespace
from typing import Any

import gymnasium as gym
import numpy as np

from pfrl_gym.algos.groups import (
    AUTO_WORKERS,
    GroupRolloutEnv,
    MemberSpec,
    _call_wrappers,
    _check_positive_int,
    _instruction,
    _write,
)
from pfrl_gym.wrappers.success import read_success

__all__ = [
    "AUTO_WORKERS",
    "RolloutWorkerError",
    "WorkerGroupRolloutEnv",
    "resolve_n_workers",
    "split_evenly",
    "usable_cpus",
    "worker_cpus",
]

#: seconds between liveness checks while the learner waits for a worker's reply
POLL_SECONDS = 1.0


class RolloutWorkerError(RuntimeError):
    """A rollout worker raised or died; the message names it and the cause."""


def split_evenly(n_items: int, n_parts: int) -> list[range]:
    """``n_parts`` contiguous ranges covering ``range(n_items)``, sizes differing by at most one."""
    bounds = np.linspace(0, n_items, n_parts + 1).round().astype(int)
    return [range(int(a), int(b)) for a, b in zip(bounds[:-1], bounds[1:], strict=True)]


def usable_cpus() -> int:
    """CPUs this process may run on: its affinity mask on Linux (``taskset``, a container's
    cpuset), else ``os.cpu_count()``."""
    if hasattr(os, "sched_getaffinity"):
        return len(os.sched_getaffinity(0))
    return os.cpu_count() or 1


def resolve_n_workers(n_workers: int | str, n_envs: int) -> int:
    """The worker count ``n_workers`` stands for: ``"auto"`` is one per usable CPU, at most ``n_envs``.

    On a 2-core machine ``"auto"`` gives 2 workers, which step a Meta-World or ALOHA group 1.8x as
    fast as one process (benchmarks/rollout_throughput.md); a run confined to one CPU gets 1.

    :raises ValueError: for anything but a positive int or ``"auto"``.
    """
    if n_workers == AUTO_WORKERS:
        return max(1, min(usable_cpus(), int(n_envs)))
    _check_positive_int(n_workers, "n_workers")
    return int(n_workers)


def worker_cpus(n_workers: int) -> list[int | None]:
    """The CPU each of ``n_workers`` workers is pinned to: this process's CPUs, one each.

    Pinned only where this process may run on exactly ``n_workers`` CPUs (Linux): a run given
    its own cores (a 2-core machine and 2 workers, or ``taskset -c 2,3`` for 2 workers). With
    more CPUs, several runs side by side would otherwise all pin to the same first ones; with
    fewer, two workers would share a CPU the scheduler could not relieve. ``None`` (not pinned)
    for every worker otherwise.
    """
    if not hasattr(os, "sched_getaffinity"):
        return [None] * n_workers
    cpus = sorted(os.sched_getaffinity(0))
    return list(cpus) if len(cpus) == n_workers else [None] * n_workers


def _member_state(env: gym.Env) -> tuple[str | None, str | None]:
    """``(task_name, instruction)`` of a member after its reset (multi-task envs switch both)."""
    task = getattr(env.unwrapped, "task_name", None)
    return (None if task is None else str(task)), _instruction(env)


def _stack(observations: list[Any]) -> Any:
    if isinstance(observations[0], dict):
        return {key: np.stack([o[key] for o in observations]) for key in observations[0]}
    return np.stack(observations)


def _worker_main(
    connection: multiprocessing.connection.Connection,
    specs: Sequence[MemberSpec],
    cpu: int | None = None,
    base_wrapper: type[gym.Wrapper] | None = None,
) -> None:
    """A worker's loop: build its envs, then answer ``reset`` / ``step`` / ``call`` / ``close`` until told to stop."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the learner's to handle
    if cpu is not None:
        try:
            os.sched_setaffinity(0, {cpu})
        except OSError:  # the CPU was taken away since the learner looked (a cpuset change): run unpinned
            pass
    envs: list[gym.Env] = []
    try:
        import pfrl_gym  # noqa: F401  (registers the envs in this process)

        envs = [spec.build(base_wrapper) for spec in specs]
        connection.send(("ok", [_describe(env) for env in envs]))
        while True:
            try:
                command, payload = connection.recv()
            except EOFError:  # the learner is gone
                return
            if command == "reset":
                results = [env.reset(seed=int(seed)) for env, seed in zip(envs, payload, strict=True)]
                states = [_member_state(env) for env in envs]
                connection.send(("ok", (_stack([obs for obs, _ in results]), states)))
            elif command == "step":
                index, actions = payload
                outcomes = [envs[i].step(action) for i, action in zip(index, actions, strict=True)]
                observations = _stack([o[0] for o in outcomes]) if outcomes else None
                rewards = [float(o[1]) for o in outcomes]
                ended = [bool(o[2] or o[3]) for o in outcomes]
                successes = [read_success(o[4]) for o in outcomes]
                chunk_steps = [int(o[4].get("chunk_steps", 1)) for o in outcomes]
                connection.send(("ok", (observations, rewards, ended, successes, chunk_steps)))
            elif command == "call":  # a method of each env's wrapper layer (the base_wrapper's records)
                wrapper_type, method = payload
                connection.send(("ok", _call_wrappers(envs, wrapper_type, method)))
            elif command == "close":
                connection.send(("ok", None))
                return
            else:
                raise ValueError(f"unknown worker command {command!r}")
    except Exception:  # noqa: BLE001  (sent to the learner, which raises it with the worker's name)
        try:
            connection.send(("error", traceback.format_exc()))
        except (BrokenPipeError, OSError):
            pass
    finally:
        for env in envs:
            env.close()
        connection.close()


def _describe(env: gym.Env) -> dict[str, Any]:
    spec = env.spec
    return {
        "observation_space": env.observation_space,
        "action_space": env.action_space,
        "env_id": None if spec is None else spec.id,
        "max_episode_steps": None if spec is None else spec.max_episode_steps,
        "state": _member_state(env),
    }


class _MemberProxy:
    """What :class:`GroupRolloutEnv` reads of a member env that lives in a worker (spaces, limits, names)."""

    def __init__(self, description: dict[str, Any], chunk_size: int):
        self.observation_space = description["observation_space"]
        self.action_space = description["action_space"]
        self.spec = SimpleNamespace(id=description["env_id"], max_episode_steps=description["max_episode_steps"])
        self.chunk_size = chunk_size
        self.task_name, self.instruction = description["state"]

    @property
    def unwrapped(self) -> _MemberProxy:
        return self

    def get_wrapper_attr(self, name: str) -> Any:
        if name in ("chunk_size", "instruction") and getattr(self, name) is not None:
            return getattr(self, name)
        raise AttributeError(name)

    def close(self) -> None:  # the worker closes the real env
        pass


class WorkerGroupRolloutEnv(GroupRolloutEnv):
    """A :class:`~pfrl_gym.algos.groups.GroupRolloutEnv` whose member envs step in ``n_workers`` processes.

    :param specs: one :class:`~pfrl_gym.algos.groups.MemberSpec` per member env, group-major.
    :param group_size: ``G``, envs per group.
    :param seed: base of the reset seeds (the same rule as in-process).
    :param env_ids: one name per group (``None``: each group's env id).
    :param n_workers: worker processes (at most one per env).
    :param start_method: multiprocessing start method (``None``: ``forkserver`` where available,
        else ``spawn``; both start clean processes, safe beside torch's threads).
    :param base_wrapper: wraps every ``gym.make`` result in the workers, under the instruction and
        chunk wrappers (:func:`~pfrl_gym.algos.groups.make_group_vec_env`); a class that pickles.
    :param pin_workers: pin worker ``k`` to the ``k``-th CPU this process may run on, where it may
        run on exactly ``n_workers`` CPUs (Linux; :func:`worker_cpus`). Workers sleep while the
        learner samples, and on wake-up the scheduler often put both on one CPU: on 2 cores, 2
        workers gave 1.55x (Meta-World) and 1.52x (ALOHA) one process unpinned, 1.82x and 1.80x
        pinned (medians of 4 passes, ``benchmarks/rollout_throughput.md``).
    """

    def __init__(
        self,
        specs: Sequence[MemberSpec],
        group_size: int,
        seed: int = 0,
        env_ids: Sequence[str] | None = None,
        n_workers: int = 2,
        start_method: str | None = None,
        pin_workers: bool = True,
        base_wrapper: type[gym.Wrapper] | None = None,
    ):
        _check_positive_int(n_workers, "n_workers")
        if not specs:
            raise ValueError("WorkerGroupRolloutEnv needs at least one member spec")
        if start_method is None:
            methods = multiprocessing.get_all_start_methods()
            start_method = "forkserver" if "forkserver" in methods else "spawn"
        context = multiprocessing.get_context(start_method)
        self.slices = split_evenly(len(specs), min(int(n_workers), len(specs)))
        self.n_workers = len(self.slices)
        self.cpus = worker_cpus(self.n_workers) if pin_workers else [None] * self.n_workers
        self._connections: list[multiprocessing.connection.Connection] = []
        self._processes: list[multiprocessing.process.BaseProcess] = []
        try:
            for k, part in enumerate(self.slices):
                parent, child = context.Pipe()
                process = context.Process(
                    target=_worker_main,
                    args=(child, [specs[i] for i in part], self.cpus[k], base_wrapper),
                    daemon=True,
                )
                process.start()
                child.close()
                self._connections.append(parent)
                self._processes.append(process)
            descriptions = [d for k in range(self.n_workers) for d in self._receive(k)]
            proxies = [_MemberProxy(d, spec.chunk_size) for d, spec in zip(descriptions, specs, strict=True)]
            super().__init__(proxies, group_size, seed=seed, env_ids=env_ids)
        except BaseException:
            self._terminate()
            raise

    # --- the member hooks of GroupRolloutEnv ------------------------------------------------------

    def _reset_members(self, seeds: np.ndarray) -> None:
        for k, part in enumerate(self.slices):
            self._send(k, ("reset", [int(seeds[j]) for j in part]))
        for k, part in enumerate(self.slices):
            observations, states = self._receive(k)
            _write(self._obs, np.asarray(part), observations)
            for j, state in zip(part, states, strict=True):
                self.envs[j].task_name, self.envs[j].instruction = state

    def _step_members(
        self, index: np.ndarray, actions: np.ndarray
    ) -> tuple[list[float], list[bool], list[bool], list[int], list[dict[str, Any]]]:
        asked = []
        for k, part in enumerate(self.slices):
            mine = index[(index >= part.start) & (index < part.stop)]
            if len(mine):
                self._send(k, ("step", ((mine - part.start).tolist(), actions[mine])))
                asked.append((k, mine))
        rewards, ended, successes, chunk_steps = [], [], [], []
        for k, mine in asked:
            observations, rewards_k, ended_k, successes_k, steps_k = self._receive(k)
            _write(self._obs, mine, observations)
            rewards += rewards_k
            ended += ended_k
            successes += successes_k
            chunk_steps += steps_k
        infos = [{"is_success": s, "chunk_steps": c} for s, c in zip(successes, chunk_steps, strict=True)]
        return rewards, ended, successes, chunk_steps, infos

    def call_member_wrappers(self, wrapper_type: type[gym.Wrapper], method: str) -> list[Any]:
        for k in range(self.n_workers):
            self._send(k, ("call", (wrapper_type, method)))
        return [result for k in range(self.n_workers) for result in self._receive(k)]

    # --- transport and shutdown ---------------------------------------------------------------------

    def _died(self, k: int) -> RolloutWorkerError:
        """End every worker and describe worker ``k``'s death."""
        process, envs = self._processes[k], self.slices[k]
        self._terminate()
        return RolloutWorkerError(
            f"rollout worker {k} (pid {process.pid}) died with exit code {process.exitcode} while stepping envs "
            f"{envs.start}-{envs.stop - 1}; the run stops here (the last checkpoint is intact). Out of memory? "
            "Try fewer envs per worker."
        )

    def _send(self, k: int, message: tuple[str, Any]) -> None:
        try:
            self._connections[k].send(message)
        except (BrokenPipeError, ConnectionResetError, OSError) as error:
            self._processes[k].join(timeout=1)
            raise self._died(k) from error

    def _receive(self, k: int) -> Any:
        """Worker ``k``'s reply; raises :class:`RolloutWorkerError` (and ends every worker) if it failed or died."""
        connection, process = self._connections[k], self._processes[k]
        try:
            while not connection.poll(POLL_SECONDS):
                if not process.is_alive():
                    raise self._died(k)
            status, payload = connection.recv()
        except (EOFError, ConnectionResetError, BrokenPipeError) as error:
            self._terminate()
            raise RolloutWorkerError(
                f"rollout worker {k} (pid {process.pid}) closed its pipe (exit code {process.exitcode}); "
                "the run stops here (the last checkpoint is intact)"
            ) from error
        if status == "error":
            self._terminate()
            raise RolloutWorkerError(f"rollout worker {k} (pid {process.pid}) raised:\n{payload}")
        return payload

    def close(self) -> None:
        """Ask every worker to stop, wait briefly, then end those still running."""
        for connection in self._connections:
            try:
                connection.send(("close", None))
            except (BrokenPipeError, OSError):
                pass
        for process in self._processes:
            process.join(timeout=5)
        self._terminate()

    def _terminate(self) -> None:
        for process in self._processes:
            if process.is_alive():
                process.terminate()
            process.join(timeout=5)
        for connection in self._connections:
            connection.close()
        self._processes, self._connections = [], []

    def __del__(self) -> None:
        if getattr(self, "_processes", None):
            self._terminate()
