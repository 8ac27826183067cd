"""Shared helpers of the tests: problems with deliberate behaviour (slow, crashing, killing their worker).

They live in a module of their own, importable by name, because worker processes (spawned, and Dask's)
unpickle them by reference.  ``test_optimizers_problems.py`` checks the helpers themselves.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import signal
import time
from pathlib import Path

import numpy as np

from optimizers import ElementwiseProblem, Problem, QuadraticProblem


class SlowQuadratic(QuadraticProblem):
    """``QuadraticProblem`` that sleeps ``sleep_s`` per evaluation and logs each call to ``log_path``.

    Neither changes the results, so neither is part of ``describe()``: a run with a slow instance can be
    resumed with a fast one.
    """

    def __init__(self, dim: int = 4, *, sleep_s: float = 0.0, log_path: str | None = None, **kwargs):
        super().__init__(dim, **kwargs)
        self.sleep_s, self.log_path = sleep_s, log_path

    def evaluate(self, x):
        if self.sleep_s:
            time.sleep(self.sleep_s)
        if self.log_path is not None:
            fd = os.open(self.log_path, os.O_WRONLY | os.O_APPEND | os.O_CREAT)
            try:
                os.write(fd, (repr(np.asarray(x).tolist()) + "\n").encode())
            finally:
                os.close(fd)
        return super().evaluate(x)

    def describe(self):
        return {**super().describe(), "class": "QuadraticProblem"}


def calls(log_path) -> list[str]:
    path = Path(log_path)
    return path.read_text().splitlines() if path.exists() else []


def _point_key(x) -> str:
    return hashlib.sha1(np.asarray(x, float).tobytes()).hexdigest()


class KillingProblem(ElementwiseProblem):
    """``base``, except that evaluating a point with ``x[0] ≥ kill_from`` SIGKILLs the worker process.

    With ``once_dir`` each such point kills only on its first evaluation (a marker file per point
    remembers it across processes); without it, every time.  Refuses to kill the main process.
    """

    def __init__(self, base: Problem, kill_from: float, once_dir: str | None = None):
        self.base, self.kill_from, self.once_dir = base, kill_from, once_dir
        self.space = base.space

    def evaluate(self, x):
        if x[0] >= self.kill_from:
            if multiprocessing.parent_process() is None:
                raise RuntimeError("KillingProblem must run in a worker process")
            first = True
            if self.once_dir is not None:
                try:
                    os.close(os.open(Path(self.once_dir) / _point_key(x), os.O_CREAT | os.O_EXCL))
                except FileExistsError:
                    first = False
            if first:
                os.kill(os.getpid(), signal.SIGKILL)
        return self.base.evaluate(x)

    def describe(self):
        return self.base.describe()


class FailingProblem(ElementwiseProblem):
    """``base``, except that ``evaluate`` raises ``ValueError`` for points with ``x[0] ≥ fail_from``."""

    def __init__(self, base: Problem, fail_from: float):
        self.base, self.fail_from = base, fail_from
        self.space = base.space

    def evaluate(self, x):
        if x[0] >= self.fail_from:
            raise ValueError(f"deliberate failure at x[0]={x[0]:.3f}")
        return self.base.evaluate(x)

    def describe(self):
        return self.base.describe()


class CountingProblem(QuadraticProblem):
    """Reports, as objective ``"calls_of_this_copy"``, how many times this copy of the problem has evaluated
    (not deterministic on purpose: it shows whether a worker keeps one copy of the problem)."""

    def evaluate(self, x):
        self.calls = getattr(self, "calls", 0) + 1
        evaluation = super().evaluate(x)
        evaluation.objectives["calls_of_this_copy"] = float(self.calls)
        return evaluation


class WarmingProblem(QuadraticProblem):
    """A quadratic whose ``warm_up`` takes ``warm_s`` and appends its process id to ``log_path``."""

    def __init__(self, dim=3, *, warm_s=0.3, log_path=None, **kwargs):
        super().__init__(dim, **kwargs)
        self.warm_s, self.log_path = warm_s, log_path

    def warm_up(self):
        time.sleep(self.warm_s)
        with open(self.log_path, "a") as f:
            f.write(f"{os.getpid()}\n")


class SimulatedCrash(BaseException):
    """Stands for the process dying: not an ``Exception``, so nothing records it as a failed evaluation."""


class CrashingProblem(ElementwiseProblem):
    """``base``, except that the ``crash_at``-th call of ``evaluate`` (0-based) raises :class:`SimulatedCrash`."""

    def __init__(self, base: Problem, crash_at: int):
        self.base, self.crash_at, self.n_calls = base, crash_at, 0
        self.space = base.space

    def evaluate(self, x):
        self.n_calls += 1
        if self.n_calls - 1 == self.crash_at:
            raise SimulatedCrash(f"crash at call {self.crash_at}")
        return self.base.evaluate(x)

    def describe(self):
        return self.base.describe()
