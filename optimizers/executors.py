"""Where evaluations run: in this process, in local worker processes, on a Dask cluster, or on any executor.

:func:`make_backend` turns ``minimize``'s ``executor``/``n_workers`` arguments into a :class:`Backend`:

=============================== =====================================================================
``None``                        ``"serial"`` if ``n_workers == 1``, else ``"processes"``
``"serial"``                    one evaluation at a time, in this process
``"batched"``                   this process, each generation as one ``problem.evaluate_batch`` on
                                ``n_workers`` threads (the hexapod problem steps all its simulations
                                together in MuJoCo's thread pool: one process, one copy of everything)
``"processes"``                 ``n_workers`` local processes (``spawn`` context: MuJoCo and threads do
                                not survive ``fork``); the problem is pickled once per worker and kept
                                there (what it caches survives from one evaluation to the next)
``"dask-local"``                a new ``distributed.LocalCluster(n_workers, threads_per_worker=1,
                                processes=True, host="127.0.0.1")`` (its HTTP server on a free port),
                                closed at the end
``"dask://HOST:PORT"``          a running scheduler (``dask scheduler`` / ``dask worker tcp://HOST:PORT``);
``"tcp://HOST:PORT"``           the same (the address ``dask scheduler`` prints)
a ``concurrent.futures.Executor`` used as is (not shut down)
a ``distributed.Client``        used as is (not closed)
=============================== =====================================================================

``"processes"`` and ``"dask-local"`` with more workers than the machine has cores warn once (the
evaluations then share the cores; nothing is capped).  The Dask executors need the ``dask`` extra.

Warm-up: a problem's optional ``warm_up()`` (building environments, compiling, computing references) runs
once per problem object in each process — in a worker process's initializer, elsewhere before its first
evaluation — and never inside the time ``eval_time_s`` measures.  A worker process of ``"processes"`` exits
when its parent process dies (SIGKILL included): a thread waits on the parent's sentinel.

On Dask the problem is scattered to every worker once and shared by that worker's tasks (so it must be
thread-safe on workers with several threads); a user executor gets ``(problem, x)`` with every task.

:meth:`Backend.run_batches` is what ``minimize`` calls with each generation.  For a problem with its own
``evaluate_batch`` (``Problem.evaluates_batches``; the hexapod problem steps all its simulations together)
the serial and batched backends hand the whole generation to one ``problem.evaluate_batch`` call, the
parallel ones split it into one contiguous share per worker (per worker thread on Dask), each share one
``evaluate_batch`` call in its worker; any other problem is evaluated point by point as :meth:`Backend.run`
does.  A batch whose ``evaluate_batch`` raises is evaluated again point by point in the worker, so an error
is recorded against its own point only; a worker death fails the shares in flight, whose points are then
retried alone as below.  ``eval_time_s`` of a point in a batch is its share of the batch's time.

:meth:`Backend.run` evaluates a batch and yields each :class:`Outcome` as it completes; the caller records
and tells in ask order, so results never depend on the backend.  Faults:

- an exception raised by ``problem.evaluate`` (or a non-``Evaluation`` return) is caught in the worker;
  the outcome has ``fitness = PENALTY_FITNESS``, flag ``"evaluation_error"`` and the traceback as ``error``.
- a worker process that dies (``BrokenProcessPool``, Dask's ``KilledWorker``) fails the evaluations in
  flight.  The pool is replaced and each of them is retried once, *alone* (so an innocent bystander of a
  crash is never blamed); one that kills its worker again is recorded with ``PENALTY_FITNESS`` and flag
  ``"worker_failed"``.  With local processes at most as many evaluations as there are workers are in flight,
  so the in-flight set is exactly the set of suspects (on Dask, two per worker thread: the scheduler itself
  knows which tasks were on the dead worker).  On the ``dask-local`` cluster the scheduler's ``allowed-failures`` is 0,
  so the first death reaches us; a remote scheduler applies its own ``allowed-failures`` (Dask's default: 3
  reschedules) before we see a ``KilledWorker``.  A user-supplied ``concurrent.futures`` executor cannot be
  replaced: a worker death there raises ``RuntimeError``.
- worker processes of ``"processes"`` that die before any of them reached its initializer (a script
  without ``if __name__ == "__main__":`` under ``spawn``) raise :class:`WorkersFailedError` at once, with
  no retry.  Interrupted (Ctrl-C, SIGTERM), the backend terminates its worker processes instead of waiting
  for their evaluations.
"""

from __future__ import annotations

import asyncio
import concurrent.futures as cf
import logging
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import socket
import threading
import time
import traceback
import warnings
import weakref
from abc import ABC, abstractmethod
from collections import deque
from collections.abc import Iterator, Sequence
from dataclasses import dataclass

import numpy as np

from .base import as_integer
from .extras import require
from .problem import PENALTY_FITNESS, Evaluation, Problem

__all__ = ["Outcome", "Backend", "SerialBackend", "BatchedBackend", "ProcessBackend", "ExecutorBackend",
           "DaskBackend", "attempt_evaluation", "attempt_evaluations", "make_backend",
           "check_executor", "warm_up",
           "WorkersFailedError", "SchedulerLostError", "SPAWN_HINT"]

#: The usual cause of worker processes that cannot start, said where they fail.
SPAWN_HINT = ("with the 'spawn' start method each worker imports the main script again, so a script that "
              "calls minimize must guard it with `if __name__ == \"__main__\":`")


class WorkersFailedError(RuntimeError):
    """The workers cannot evaluate at all (they die before starting, or every first evaluation fails)."""


class SchedulerLostError(ConnectionError):
    """The Dask scheduler stopped answering during a run (it died, or the network went): one line; the
    evaluations completed before are stored, so the run can be resumed (on another executor, too)."""


class _QuietLostScheduler(logging.Filter):
    """Drops what the Dask client logs of a lost connection: the tracebacks of its reconnect attempts, and
    its "Failed to reconnect to scheduler ..., closing client" line (logged when it gives up, and also when
    the run closes it while it is still trying, with the timing of the host).  The loss is reported once, as
    a :class:`SchedulerLostError`."""

    #: The start of the line ``distributed.Client`` logs when it stops reconnecting.
    GAVE_UP = "Failed to reconnect to scheduler"

    def filter(self, record):
        if isinstance(record.msg, str) and record.msg.startswith(self.GAVE_UP):
            return False
        kind = record.exc_info[0] if record.exc_info else None
        return not (kind is not None and issubclass(kind, (OSError, TimeoutError, cf.CancelledError,
                                                           asyncio.CancelledError)))


WORKER_FAILED = "worker_failed"
EVALUATION_ERROR = "evaluation_error"


@dataclass(frozen=True)
class Outcome:
    """One finished evaluation: ``index`` in the run (ask order), the point, and what came of it.

    ``eval_time_s`` is the time ``problem.evaluate`` took in the worker (0 if the worker died);
    ``attempts`` is 2 when the evaluation was retried after a worker death.
    """

    index: int
    x: np.ndarray
    evaluation: Evaluation
    error: str | None
    eval_time_s: float
    attempts: int = 1


#: Problems warmed up in this process: ``id → (weak reference, traceback of a failed warm-up or None)``.
_WARMED: dict[int, tuple] = {}


def warm_up(problem: Problem) -> str | None:
    """Run ``problem.warm_up()`` once per problem object in this process; the traceback if it failed."""
    entry = _WARMED.get(id(problem))
    if entry is not None and entry[0]() is problem:
        return entry[1]
    error = None
    hook = getattr(problem, "warm_up", None)
    if hook is not None:
        try:
            hook()
        except Exception:
            error = traceback.format_exc()
    try:
        ref = weakref.ref(problem)
    except TypeError:  # not weak-referenceable: keep it alive instead
        ref = (lambda kept: lambda: kept)(problem)
    _WARMED[id(problem)] = (ref, error)
    return error


def attempt_evaluation(problem: Problem, x) -> tuple[Evaluation | None, str | None, float]:
    """Run in the worker: ``(evaluation, None, seconds)`` or ``(None, traceback, seconds)``.

    ``seconds`` is the time of ``problem.evaluate`` alone; the problem's warm-up (first call in a process)
    comes before it and is not counted.
    """
    failed_warm_up = warm_up(problem)
    if failed_warm_up is not None:
        return None, "the problem's warm_up() failed in this worker:\n" + failed_warm_up, 0.0
    start = time.perf_counter()
    try:
        evaluation = problem.evaluate(np.asarray(x, dtype=float))
        if not isinstance(evaluation, Evaluation):
            raise TypeError(f"{type(problem).__name__}.evaluate returned {type(evaluation).__name__}, "
                            "not an Evaluation")
        return evaluation, None, time.perf_counter() - start
    except Exception:
        return None, traceback.format_exc(), time.perf_counter() - start


def attempt_evaluations(problem: Problem, xs, threads: int = 1) -> list[tuple[Evaluation | None, str | None, float]]:
    """Run in the worker: ``problem.evaluate_batch(xs, threads=threads)`` as one ``attempt_evaluation`` answer
    per point (its seconds: an equal share of the batch's); if the batch call raises, or does not return one
    ``Evaluation`` per point, each point is evaluated alone so that an error names its own point."""
    xs = [np.asarray(x, dtype=float) for x in xs]
    failed_warm_up = warm_up(problem)  # before the clock, as in attempt_evaluation
    if failed_warm_up is not None:
        return [(None, "the problem's warm_up() failed in this worker:\n" + failed_warm_up, 0.0) for _ in xs]
    start = time.perf_counter()
    try:
        evaluations = list(problem.evaluate_batch(xs, threads=threads))
        if len(evaluations) != len(xs) or not all(isinstance(e, Evaluation) for e in evaluations):
            raise TypeError(f"{type(problem).__name__}.evaluate_batch did not return one Evaluation per point")
    except Exception:
        return [attempt_evaluation(problem, x) for x in xs]
    share = (time.perf_counter() - start) / max(len(xs), 1)
    return [(e, None, share) for e in evaluations]


def _shares(items: list, n: int) -> list[list]:
    """``items`` in ``n`` contiguous shares (ask order) of sizes differing by at most one; no empty share (the
    bounds of ``hexapod_gym.batch.contiguous_bounds``, which the robot's batches use; a test ties the two)."""
    n = max(1, min(n, len(items)))
    bounds = [len(items) * t // n for t in range(n + 1)]
    return [items[a:b] for a, b in zip(bounds[:-1], bounds[1:])]


def _outcome(index: int, x, raw, attempts: int = 1) -> Outcome:
    evaluation, error, seconds = raw
    if evaluation is None:
        evaluation = Evaluation(PENALTY_FITNESS, {}, (EVALUATION_ERROR,))
    return Outcome(index, np.asarray(x, float), evaluation, error, float(seconds), attempts)


def _worker_failed(index: int, x) -> Outcome:
    return Outcome(index, np.asarray(x, float), Evaluation(PENALTY_FITNESS, {}, (WORKER_FAILED,)),
                   "the worker process died twice while evaluating this point", 0.0, 2)


class Backend(ABC):
    """Evaluates batches of points of one problem; a context manager that releases what it started."""

    #: How many evaluations run at once.
    n_workers: int = 1

    def __init__(self, problem: Problem):
        self.problem = problem

    @abstractmethod
    def run(self, items: Sequence[tuple[int, np.ndarray]]) -> Iterator[Outcome]:
        """Evaluate ``(index, x)`` items; yield each outcome as it completes (any order)."""

    #: the threads each ``evaluate_batch`` call may use
    threads: int = 1

    def run_batches(self, items: Sequence[tuple[int, np.ndarray]]) -> Iterator[Outcome]:
        """Evaluate ``(index, x)`` items through ``problem.evaluate_batch``; yield each outcome as its batch
        completes.  Here: the items as one batch.  A problem without its own ``evaluate_batch`` is evaluated
        point by point (:meth:`run`), so that each result is stored the moment it completes."""
        if not getattr(self.problem, "evaluates_batches", False):
            yield from self.run(items)
            return
        items = list(items)
        if not items:
            return
        for (index, x), raw in zip(items, attempt_evaluations(self.problem, [x for _, x in items], self.threads)):
            yield _outcome(index, x, raw)

    def close(self, cancel: bool = False) -> None:  # noqa: B027 (optional hook: a backend without workers has nothing to release)
        """Release workers this backend started (``cancel``: do not wait for evaluations in flight)."""

    def __enter__(self):
        return self

    def __exit__(self, exc_type, *_):
        self.close(cancel=exc_type is not None)


class SerialBackend(Backend):
    """Evaluations one after another in this process (no protection against a crash of the process)."""

    def run(self, items):
        for index, x in items:
            yield _outcome(index, x, attempt_evaluation(self.problem, x))


class BatchedBackend(SerialBackend):
    """This process: each generation is one ``problem.evaluate_batch`` call on ``threads`` threads."""

    def __init__(self, problem: Problem, threads: int):
        super().__init__(problem)
        self.threads = threads


class _WorkerDied(Exception):
    pass


class _FuturesBackend(Backend):
    """Futures machinery shared by the parallel backends: bounded in-flight set, retry after a worker death.

    The defaults are for ``concurrent.futures``; the Dask backend overrides them.
    """

    @abstractmethod
    def _submit(self, x): ...

    @abstractmethod
    def _replace(self) -> None:
        """Make the backend usable again after a worker died."""

    def _wait_first(self, futures) -> set:
        return cf.wait(futures, return_when=cf.FIRST_COMPLETED).done

    def _is_worker_death(self, exc: BaseException) -> bool:
        return isinstance(exc, cf.BrokenExecutor)  # BrokenProcessPool is one

    def _capacity(self) -> int:
        return self.n_workers

    def _result(self, future):
        try:
            return future.result()
        except Exception as exc:
            if self._is_worker_death(exc):
                self._check_workers_started()
                raise _WorkerDied from exc
            raise

    def _check_workers_started(self) -> None:
        """Raise :class:`WorkersFailedError` if no worker ever started (then retrying is pointless)."""

    def run(self, items):
        queue, in_flight, suspects = deque(items), {}, []
        capacity = self._capacity()
        while queue or in_flight:
            while queue and len(in_flight) < capacity and not suspects:
                index, x = queue.popleft()
                in_flight[self._submit(x)] = (index, x)
            for future in self._wait_first(list(in_flight)):
                index, x = in_flight.pop(future)
                try:
                    yield _outcome(index, x, self._result(future))
                except _WorkerDied:
                    suspects.append((index, x))
            if suspects and not in_flight:
                self._replace()
                for index, x in sorted(suspects, key=lambda item: item[0]):
                    yield self._retry_alone(index, x)
                suspects = []

    def _submit_batch(self, xs):
        raise NotImplementedError

    def _n_shares(self) -> int:
        return self.n_workers

    def run_batches(self, items):
        """One share of ``items`` per worker, each one ``evaluate_batch`` call; after a worker death, every
        point of the shares in flight is retried alone (:meth:`run`'s rule).  A problem without its own
        ``evaluate_batch`` is evaluated point by point (:meth:`run`)."""
        if not getattr(self.problem, "evaluates_batches", False):
            yield from self.run(items)
            return
        in_flight, suspects = {}, []
        for share in _shares(list(items), self._n_shares()):
            if share:
                in_flight[self._submit_batch([x for _, x in share])] = share
        while in_flight:
            for future in self._wait_first(list(in_flight)):
                share = in_flight.pop(future)
                try:
                    raws = self._result(future)
                except _WorkerDied:
                    suspects.extend(share)
                    continue
                for (index, x), raw in zip(share, raws):
                    yield _outcome(index, x, raw)
        if suspects:
            self._replace()
            for index, x in sorted(suspects, key=lambda item: item[0]):
                yield self._retry_alone(index, x)

    def _retry_alone(self, index: int, x) -> Outcome:
        future = self._submit(x)
        self._wait_first([future])
        try:
            return _outcome(index, x, self._result(future), attempts=2)
        except _WorkerDied:
            self._replace()
            return _worker_failed(index, x)


#: The problem of a worker process of a :class:`ProcessBackend` (set by its initializer).
_WORKER_PROBLEM: Problem | None = None


#: Why the problem could not be installed in this worker (its traceback), if it could not.
_WORKER_ERROR: str | None = None


def _exit_with_parent() -> None:
    parent = multiprocessing.parent_process()
    if parent is None:
        return
    multiprocessing.connection.wait([parent.sentinel])  # ready when the parent process has ended
    os._exit(1)


def _install_problem(problem_bytes: bytes, started) -> None:
    """Worker initializer: exit with the parent; leave Ctrl-C and SIGTERM to the parent; keep the problem
    for the worker's lifetime and warm it up; count the workers that got this far in ``started``."""
    global _WORKER_PROBLEM, _WORKER_ERROR
    threading.Thread(target=_exit_with_parent, name="exit-with-parent", daemon=True).start()
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    with started.get_lock():
        started.value += 1
    try:
        _WORKER_PROBLEM = pickle.loads(problem_bytes)
    except Exception:
        _WORKER_ERROR = "the problem could not be unpickled in a worker process:\n" + traceback.format_exc()
        return
    warm_up(_WORKER_PROBLEM)  # a failure is reported by each evaluation


def _evaluate_installed(x):
    if _WORKER_PROBLEM is None:
        return None, _WORKER_ERROR, 0.0
    return attempt_evaluation(_WORKER_PROBLEM, x)


def _evaluate_installed_batch(xs):
    if _WORKER_PROBLEM is None:
        return [(None, _WORKER_ERROR, 0.0) for _ in xs]
    return attempt_evaluations(_WORKER_PROBLEM, xs)


class ProcessBackend(_FuturesBackend):
    """``n_workers`` local processes (a ``ProcessPoolExecutor``), replaced when one of them dies."""

    def __init__(self, problem: Problem, n_workers: int, *, start_method: str = "spawn"):
        super().__init__(problem)
        self.n_workers = n_workers
        self._context = multiprocessing.get_context(start_method)
        self._problem_bytes = pickle.dumps(problem)
        self._started = self._context.Value("i", 0)  # worker processes that reached their initializer
        self.pool = self._new_pool()
        self.replacements = 0

    def _new_pool(self) -> cf.ProcessPoolExecutor:
        return cf.ProcessPoolExecutor(self.n_workers, mp_context=self._context, initializer=_install_problem,
                                      initargs=(self._problem_bytes, self._started))

    def _check_workers_started(self):
        if self._started.value == 0:
            self.close(cancel=True)
            raise WorkersFailedError(f"the worker processes died before they could start (their tracebacks, "
                                     f"if any, are on stderr above): {SPAWN_HINT}")

    def _submit(self, x):
        return self._submit_to_pool(_evaluate_installed, x)

    def _submit_batch(self, xs):
        return self._submit_to_pool(_evaluate_installed_batch, xs)

    def _submit_to_pool(self, fn, arg):
        """``pool.submit(fn, arg)``; a pool already broken gives a failed future (a worker death), not an error."""
        try:
            return self.pool.submit(fn, arg)
        except cf.process.BrokenProcessPool as exc:
            failed = cf.Future()
            failed.set_exception(exc)
            return failed

    def _replace(self):
        self.pool.shutdown(wait=True, cancel_futures=True)
        self.pool = self._new_pool()
        self.replacements += 1

    def close(self, cancel=False):
        if cancel:  # interrupted: end the evaluations in flight instead of waiting for them
            for process in list((getattr(self.pool, "_processes", None) or {}).values()):
                if process.is_alive():
                    process.terminate()
        self.pool.shutdown(wait=True, cancel_futures=True)


class ExecutorBackend(_FuturesBackend):
    """A user-supplied ``concurrent.futures.Executor`` (never shut down here; cannot be replaced)."""

    def __init__(self, problem: Problem, executor: cf.Executor, n_workers: int):
        super().__init__(problem)
        self.executor = executor
        self.n_workers = getattr(executor, "_max_workers", n_workers)

    def _submit(self, x):
        return self.executor.submit(attempt_evaluation, self.problem, x)

    def _submit_batch(self, xs):
        return self.executor.submit(attempt_evaluations, self.problem, xs)

    def _replace(self):
        raise RuntimeError("a worker of the executor passed to minimize died and that executor cannot be "
                           "replaced; use executor='processes' (or 'dask-local') for fault tolerance")


class DaskBackend(_FuturesBackend):
    """A ``distributed.Client``; dead workers are restarted by their nanny, the scheduler re-routes tasks."""

    def __init__(self, problem: Problem, client, *, cluster=None, owns_client: bool = False):
        super().__init__(problem)
        self.client, self.cluster, self._owns_client = client, cluster, owns_client
        self.n_workers = max(1, sum(client.nthreads().values()))
        self._quiet = _QuietLostScheduler()
        logging.getLogger("distributed.client").addFilter(self._quiet)
        self._scatter()

    def _lost(self, exc: BaseException) -> SchedulerLostError | None:
        """The scheduler's loss, in one line, if ``exc`` is one (a cancelled future, a closed connection)."""
        if not isinstance(exc, (OSError, TimeoutError, cf.CancelledError)):
            return None
        address = getattr(self.client.scheduler, "address", None) or "(unknown address)"
        reason = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        return SchedulerLostError(f"the Dask scheduler at {address} stopped answering ({type(exc).__name__}: "
                                  f"{reason}); the evaluations completed before are stored, resume the run to "
                                  f"continue it (on another executor if the scheduler is gone)")

    def _result(self, future):
        try:
            return super()._result(future)
        except Exception as exc:
            lost = self._lost(exc)
            if lost is not None:
                raise lost from None
            raise

    def _scatter(self) -> None:
        # One copy of the problem per worker, kept there: every task on a worker gets the same object, so
        # whatever the problem caches (compiled models, environments) is built once per worker.
        self._problem_future = self.client.scatter(self.problem, broadcast=True, hash=False)

    def _capacity(self):
        # Two tasks per worker thread, so that each worker has its next task at hand when one finishes (the
        # scheduler's round trip costs ~10 ms); the scheduler knows which tasks were on a worker that died.
        return 2 * max(1, sum(self.client.nthreads().values()))

    def _submit(self, x):
        return self.client.submit(attempt_evaluation, self._problem_future, x, pure=False)

    def _n_shares(self):
        return max(1, sum(self.client.nthreads().values()))

    def _submit_batch(self, xs):
        return self.client.submit(attempt_evaluations, self._problem_future, xs, pure=False)

    def _wait_first(self, futures):
        from distributed import wait

        try:
            return wait(futures, return_when="FIRST_COMPLETED").done
        except Exception as exc:
            lost = self._lost(exc)
            if lost is not None:
                raise lost from None
            raise

    def _is_worker_death(self, exc):
        from distributed import KilledWorker

        return isinstance(exc, KilledWorker)

    def _replace(self):
        self._scatter()  # the dead worker's copy is gone; make sure every worker (and its restart) has one

    def close(self, cancel=False):
        try:
            if self._owns_client:
                self.client.close()
            if self.cluster is not None:
                self.cluster.close()
        finally:
            logging.getLogger("distributed.client").removeFilter(self._quiet)


def _local_dask(problem: Problem, n_workers: int) -> DaskBackend:
    require("distributed", "executor 'dask-local'")
    import dask
    from distributed import Client, LocalCluster

    with dask.config.set({"distributed.scheduler.allowed-failures": 0}):
        cluster = LocalCluster(n_workers=n_workers, threads_per_worker=1, processes=True, host="127.0.0.1",
                               dashboard_address=":0", silence_logs=logging.ERROR)
    return DaskBackend(problem, Client(cluster), cluster=cluster, owns_client=True)


_EXECUTOR_NAMES = "'serial', 'processes', 'batched', 'dask-local', 'dask://HOST:PORT' (or 'tcp://HOST:PORT')"
_SCHEDULER_PREFIXES = ("dask://", "tcp://")


def _scheduler_address(executor: str) -> str | None:
    """``HOST:PORT`` of a ``dask://`` or ``tcp://`` executor string, else ``None``."""
    for prefix in _SCHEDULER_PREFIXES:
        if executor.startswith(prefix):
            return executor[len(prefix):]
    return None


def check_executor(executor, n_workers: int) -> None:
    """Raise a ``ValueError`` naming the problem if ``executor``/``n_workers`` cannot work; starts nothing.

    Strings are checked fully (name, ``serial`` with one worker, ``dask://HOST:PORT`` or ``tcp://HOST:PORT``
    with an integer port); executor and client objects are accepted as they are (:func:`make_backend`
    checks their type).  ``n_workers``: an integer ≥ 1 (:func:`~optimizers.base.as_integer`).
    """
    n_workers = as_integer("n_workers", n_workers, 1)
    if not isinstance(executor, str):
        return
    address = _scheduler_address(executor)
    if executor == "serial":
        if n_workers != 1:
            raise ValueError(f"executor='serial' evaluates one point at a time; n_workers must be 1, got {n_workers}")
    elif address is not None:
        host, _, port = address.rpartition(":")
        if not host or not port.isdigit() or not 0 < int(port) < 65536:
            raise ValueError(f"executor {executor!r}: expected dask://HOST:PORT or tcp://HOST:PORT with a port "
                             f"in [1, 65535]")
        require("distributed", f"executor {executor!r}")
    elif executor == "dask-local":
        require("distributed", f"executor {executor!r}")
    elif executor not in ("processes", "batched"):
        raise ValueError(f"executor must be None, {_EXECUTOR_NAMES}, a concurrent.futures.Executor or a "
                         f"distributed.Client, got {executor!r}")


def make_backend(executor, n_workers: int, problem: Problem) -> Backend:
    """The backend for ``minimize(executor=…, n_workers=…)`` (see the module docstring for the forms)."""
    if executor is None and isinstance(n_workers, (int, np.integer)) and not isinstance(n_workers, bool):
        executor = "serial" if n_workers == 1 else "processes"
    check_executor(executor, n_workers)
    n_workers = int(n_workers)
    cores = _cores()
    if executor in ("processes", "dask-local") and n_workers > cores:
        warnings.warn(f"n_workers={n_workers} is more than this machine's {cores} cores: the {n_workers} worker "
                      f"processes will share them (each evaluation runs slower; nothing gets faster)", stacklevel=3)
    if isinstance(executor, str):
        if executor not in ("serial", "batched"):
            try:
                pickle.dumps(problem)
            except Exception as exc:
                raise ValueError(f"executor {executor!r} ships the problem to workers, but "
                                 f"{type(problem).__name__} cannot be pickled: {exc}") from exc
        if executor == "serial":
            return SerialBackend(problem)
        if executor == "batched":
            return BatchedBackend(problem, n_workers)
        if executor == "processes":
            return ProcessBackend(problem, n_workers)
        if executor == "dask-local":
            return _local_dask(problem, n_workers)
        if _scheduler_address(executor) is not None:
            require("distributed", f"executor {executor!r}")
            from distributed import Client

            address = "tcp://" + _scheduler_address(executor)
            try:
                _expect_dask_handshake(_scheduler_address(executor), executor)
                client = Client(address, timeout="10s")
            except _NoScheduler:
                raise
            except Exception as exc:  # nothing listens (OSError, TimeoutError), or another server answers: its
                # bytes read as a Dask message fail anyhow (a NumPy MemoryError for a "length" of gigabytes, ...)
                raise ConnectionError(f"executor {executor!r}: no Dask scheduler answers at {address} "
                                      f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else ''})"
                                      ) from exc
            try:
                return DaskBackend(problem, client, owns_client=True)
            except Exception as exc:
                client.close()
                raise ConnectionError(f"executor {executor!r}: the Dask scheduler at {address} does not serve "
                                      f"this run ({type(exc).__name__}: {exc})") from exc
    elif isinstance(executor, cf.Executor):
        return ExecutorBackend(problem, executor, n_workers)
    elif type(executor).__module__.split(".")[0] == "distributed" and type(executor).__name__ == "Client":
        return DaskBackend(problem, executor)
    raise ValueError(f"executor must be None, {_EXECUTOR_NAMES}, a concurrent.futures.Executor or a "
                     f"distributed.Client, got {executor!r}")


class _NoScheduler(ConnectionError):
    """A server answers at the address, but it is not a Dask scheduler (the message says why)."""


#: How long a scheduler may take to greet a new connection [s] (a live one does within milliseconds).
_HANDSHAKE_TIMEOUT_S = 5.0


def _expect_dask_handshake(host_port: str, executor: str) -> None:
    """Connect to ``host_port`` and read the greeting a Dask scheduler sends first: one message of Dask's
    TCP framing (an 8-byte little-endian length, then frames) holding its handshake (``pickle-protocol``).
    A server of another kind (an HTTP server waits for a request) is told apart before the Dask client
    reads its bytes as a message and hangs or fails deep inside (a ``ConnectionError``, one line)."""
    host, _, port = host_port.rpartition(":")
    where = f"executor {executor!r}: no Dask scheduler answers at tcp://{host_port}"
    with socket.create_connection((host.strip("[]"), int(port)), timeout=_HANDSHAKE_TIMEOUT_S) as conn:
        conn.settimeout(_HANDSHAKE_TIMEOUT_S)
        data = b""
        try:
            while len(data) < 8 or len(data) < 8 + int.from_bytes(data[:8], "little"):
                chunk = conn.recv(65536)
                if not chunk:
                    raise _NoScheduler(f"{where} (the server closed the connection without a Dask greeting)")
                data += chunk
                if len(data) >= 8 and not 0 < int.from_bytes(data[:8], "little") < 1 << 16:
                    raise _NoScheduler(f"{where} (the server's first bytes are not a Dask message)")
        except TimeoutError:
            raise _NoScheduler(f"{where} (the server sent no Dask greeting within {_HANDSHAKE_TIMEOUT_S:g} s: "
                                  f"a server of another kind?)") from None
    if b"pickle-protocol" not in data:
        raise _NoScheduler(f"{where} (the server's first message is not a Dask handshake)")


def _cores() -> int:
    """The cores this process may run on."""
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1
