"""Where the runs of a multi-run command execute: local processes, or Ray tasks on a cluster.

A multi-run command (``pfrl-zoo train --seeds``, ``pfrl-zoo benchmark``) hands each run to a
:class:`RunExecutor` as a picklable function and its arguments, and gets a
:class:`concurrent.futures.Future` of the function's return value back::

    executor = make_executor(jobs=2)                    # or make_executor(1, ray=True, ray_address="auto")
    try:
        futures = [executor.submit(train_one, options, resources=RunResources(cpus=1)) for options in runs]
        results = [future.result() for future in futures]
    finally:
        executor.shutdown()

Runs are independent: each writes its own run folder (under a path given in its arguments, which
on a cluster must be storage every node sees) and returns a small result record; the driver
collects the records and writes any tables itself. Nothing here imports Ray unless a
:class:`RayExecutor` is made (``pfrl-zoo`` without ``--ray`` never imports it). ``docs/scaling.md``
says how to use a cluster.

Failures are reported, never dropped, and both executors treat them alike: an exception raised by
a run reaches its future (with the worker's traceback text) and is not retried; a run whose worker
process dies (killed, out of memory) is started again ``max_retries`` times, then its future fails
(locally with :class:`concurrent.futures.process.BrokenProcessPool`, under Ray with Ray's
``WorkerCrashedError``). A death costs only that run: every local run has a process of its own.
"""

from __future__ import annotations

import concurrent.futures
import multiprocessing
import os
import queue
import sys
import threading
from collections.abc import Callable, Mapping
from concurrent.futures.process import BrokenProcessPool
from dataclasses import dataclass
from typing import Any, Protocol, TypeVar, runtime_checkable

from pfrl_gym.zoo.errors import ZooError

__all__ = [
    "RAY_INSTALL_HINT",
    "LocalExecutor",
    "RayExecutor",
    "RunExecutor",
    "RunResources",
    "failure_message",
    "make_executor",
]

T = TypeVar("T")

RAY_INSTALL_HINT = 'pip install "pfrl-gym[ray]"'


@dataclass(frozen=True)
class RunResources:
    """What one run asks of the machine it runs on (Ray schedules by it; local processes ignore it).

    :param cpus: CPU cores (Ray's ``num_cpus``); fractions share a core.
    :param gpus: GPUs (Ray's ``num_gpus``); fractions share a GPU.
    """

    cpus: float = 1.0
    gpus: float = 0.0

    def __post_init__(self) -> None:
        if self.cpus < 0 or self.gpus < 0:
            raise ZooError(f"run resources must be >= 0, got cpus={self.cpus}, gpus={self.gpus}")


@runtime_checkable
class RunExecutor(Protocol):
    """Runs picklable functions somewhere and returns futures of their results."""

    def submit(self, fn: Callable[..., T], /, *args: Any, resources: RunResources) -> concurrent.futures.Future[T]:
        """Start ``fn(*args)`` with ``resources``; the future holds its return value or its exception."""
        ...

    def shutdown(self) -> None:
        """Release the workers (waits for the runs still running)."""
        ...


class _ShutdownOnExit:
    """``with executor:`` calls :meth:`shutdown` on the way out."""

    def shutdown(self) -> None:
        raise NotImplementedError

    def __enter__(self):
        return self

    def __exit__(self, *exc_info: object) -> None:
        self.shutdown()


class LocalExecutor(_ShutdownOnExit):
    """``jobs`` runs at a time, each in a fresh ``spawn`` process of this machine (resources are not checked).

    Runs start in the order they were submitted. Spawned processes import everything anew (no
    CUDA or thread state is inherited), so ``fn`` must be importable: a module-level function,
    not a lambda or a nested function. Each run gets a process of its own, so a process that
    dies takes only its run with it; that run is started again up to ``max_retries`` times.

    :param jobs: processes at a time (>= 1).
    :param in_process: run each function at once in this process instead (``jobs`` must be 1):
        for debugging, since breakpoints and tracebacks then work as usual.
    :param max_retries: re-executions of a run whose process died (>= 0), as :class:`RayExecutor`'s.
    """

    def __init__(self, jobs: int = 1, in_process: bool = False, max_retries: int = 2) -> None:
        if jobs < 1:
            raise ZooError(f"--jobs must be >= 1, got {jobs}")
        if in_process and jobs != 1:
            raise ZooError(f"in-process runs execute one at a time; use jobs=1 (got {jobs}) or in_process=False")
        if max_retries < 0:
            raise ZooError(f"max_retries must be >= 0, got {max_retries}")
        self.jobs = jobs
        self.in_process = in_process
        self.max_retries = max_retries
        self._queue: queue.SimpleQueue[tuple[concurrent.futures.Future[Any], Callable[..., Any], tuple] | None]
        self._queue = queue.SimpleQueue()
        self._workers: list[threading.Thread] = []
        if not in_process:
            for _ in range(jobs):
                worker = threading.Thread(target=self._work, daemon=True)
                worker.start()
                self._workers.append(worker)

    def submit(self, fn: Callable[..., T], /, *args: Any, resources: RunResources) -> concurrent.futures.Future[T]:
        future: concurrent.futures.Future[T] = concurrent.futures.Future()
        if not self.in_process:
            self._queue.put((future, fn, args))
            return future
        try:
            future.set_result(fn(*args))
        except Exception as error:  # noqa: BLE001  (the future carries it, as a process's would)
            future.set_exception(error)
        return future

    def _work(self) -> None:
        """One of the ``jobs`` slots: take the next run, execute it in its own process, repeat."""
        context = multiprocessing.get_context("spawn")
        while (item := self._queue.get()) is not None:
            future, fn, args = item
            if not future.set_running_or_notify_cancel():
                continue
            for attempt in range(self.max_retries + 1):
                with concurrent.futures.ProcessPoolExecutor(
                    max_workers=1, mp_context=context, initializer=_end_with_driver, initargs=(os.getpid(),)
                ) as process:
                    try:
                        future.set_result(process.submit(fn, *args).result())
                    except BrokenProcessPool as error:  # the process died: start the run again
                        if attempt == self.max_retries:
                            future.set_exception(error)
                        continue
                    except BaseException as error:  # noqa: BLE001  (the run's own exception: not retried)
                        future.set_exception(error)
                    break

    def shutdown(self) -> None:
        for _ in self._workers:
            self._queue.put(None)
        for worker in self._workers:
            worker.join()
        self._workers.clear()


def _end_with_driver(driver_pid: int) -> None:
    """Initializer of a run's process: end it when the driver process ends, however it ends.

    On Linux the kernel sends the run ``SIGTERM`` once its parent dies (``PR_SET_PDEATHSIG``), so a
    driver stopped by a signal or killed leaves no orphaned runs behind (its own exit handlers,
    which would shut the pool down, do not run then). A driver already gone when this runs ends
    the run at once. Elsewhere nothing changes.
    """
    if not sys.platform.startswith("linux"):
        return
    import ctypes
    import signal

    pr_set_pdeathsig = 1
    ctypes.CDLL(None, use_errno=True).prctl(pr_set_pdeathsig, int(signal.SIGTERM))
    if os.getppid() != driver_pid:  # the driver died before the request was in place
        os._exit(1)


class RayExecutor(_ShutdownOnExit):
    """Each run is a Ray task asking for its :class:`RunResources`, on a local Ray instance or a cluster.

    Ray is imported here and nowhere else. If Ray is not initialised yet, ``ray.init`` is called
    with ``address``, without a dashboard: ``None`` joins the cluster in ``RAY_ADDRESS`` if that is
    set (as in a ``ray job submit`` driver) and otherwise starts a new local instance for this
    executor; ``"auto"`` joins the cluster started on this machine with ``ray start`` (an error if
    there is none); ``"host:6379"`` a given one, ``"ray://host:10001"`` through Ray Client. If Ray is
    initialised already, that connection is used, and left open by :meth:`shutdown`.

    Worker deaths (a killed or crashed process, a lost node) are retried up to ``max_retries``
    times; an exception raised by ``fn`` is not retried: its future raises it as Ray's
    ``RayTaskError``, an instance of the original exception's class whose message holds the
    worker's traceback (:func:`failure_message` gives the original one-line message).

    :param address: cluster to join (``ray.init(address=...)``).
    :param max_retries: re-executions of a run whose worker died (>= 0).
    :param init_kwargs: further ``ray.init`` keywords, e.g. ``{"num_cpus": 2}`` for a local instance.
    """

    def __init__(
        self, address: str | None = None, max_retries: int = 2, init_kwargs: dict[str, Any] | None = None
    ) -> None:
        if max_retries < 0:
            raise ZooError(f"max_retries must be >= 0, got {max_retries}")
        try:
            import ray
        except ImportError as error:
            raise ZooError(f"--ray needs Ray, which is not installed; install it with {RAY_INSTALL_HINT}") from error
        self._ray = ray
        self.max_retries = max_retries
        self._started_ray = not ray.is_initialized()
        if self._started_ray:
            # include_dashboard only matters when a local instance is started; Ray ignores it when joining
            kwargs = {"include_dashboard": False, "ignore_reinit_error": True, **(init_kwargs or {})}
            if address is None and "RAY_ADDRESS" not in os.environ:
                address = "local"  # not a cluster found by chance in /tmp/ray (perhaps a dead one)
            try:
                ray.init(address=address, **kwargs)
            except ConnectionError as error:
                raise ZooError(
                    f"no Ray cluster at {address!r} ({error}); start one with `ray start --head` "
                    "or leave --ray-address out for a local instance"
                ) from error
        self._remote_functions: dict[Callable[..., Any], Any] = {}

    def submit(self, fn: Callable[..., T], /, *args: Any, resources: RunResources) -> concurrent.futures.Future[T]:
        remote = self._remote_functions.get(fn)
        if remote is None:  # export each function to the cluster once
            remote = self._remote_functions[fn] = self._ray.remote(fn)
        task = remote.options(
            num_cpus=resources.cpus,
            num_gpus=resources.gpus,
            max_retries=self.max_retries,
            retry_exceptions=False,
        )
        return task.remote(*args).future()

    def shutdown(self) -> None:
        if self._started_ray and self._ray.is_initialized():
            self._ray.shutdown()

    def cluster_resources(self) -> dict[str, float]:
        """The cluster's total resources (``{"CPU": 16.0, "GPU": 2.0, ...}``), e.g. to size a run request."""
        return dict(self._ray.cluster_resources())


def workers_per_run(jobs: int, ray: bool = False) -> int:
    """What ``n_workers: auto`` stands for in each of ``jobs`` runs side by side: an equal share of
    the CPUs this process may use (at least 1); 1 under Ray, whose tasks ask for their CPUs."""
    if ray:
        return 1
    from pfrl_gym.algos.rollout_workers import usable_cpus

    return max(1, usable_cpus() // max(1, int(jobs)))


def with_worker_share(hyperparams: dict[str, Any], resolved: Mapping[str, Any], workers: int) -> dict[str, Any]:
    """``hyperparams`` with ``n_workers: workers`` where the run's resolved config says ``n_workers: auto``
    (a run beside others takes its share of the CPUs, :func:`workers_per_run`)."""
    from pfrl_gym.algos.groups import AUTO_WORKERS

    if resolved.get("n_workers") != AUTO_WORKERS:
        return hyperparams
    return {**hyperparams, "n_workers": int(workers)}


def make_executor(jobs: int = 1, ray: bool = False, ray_address: str | None = None) -> RunExecutor:
    """The executor of ``--jobs J [--ray [--ray-address A]]``: ``J`` local processes, or Ray tasks.

    ``jobs`` is ignored under Ray (the cluster's free resources decide how many runs run at once).
    :class:`ZooError` if ``ray`` is asked for but not installed, or ``ray_address`` is given without it.
    """
    if ray:
        return RayExecutor(address=ray_address)
    if ray_address is not None:
        raise ZooError("--ray-address names a Ray cluster; add --ray to run there")
    return LocalExecutor(jobs)


def failure_message(error: BaseException) -> str:
    """One line for a failed run: ``ValueError: bad seed``, without Ray's traceback text.

    A Ray task's exception is reported by the exception it wraps (``RayTaskError.cause``), so the
    line is the same in local and Ray mode; other errors (``WorkerCrashedError``, ``BrokenProcessPool``,
    ...) by their own message.
    """
    ray_exceptions = sys.modules.get("ray.exceptions")  # loaded if the error can be one of Ray's
    if ray_exceptions is not None and isinstance(error, ray_exceptions.RayTaskError):
        error = error.cause
    text = " ".join(str(error).split())
    return f"{type(error).__name__}: {text}" if text else type(error).__name__
