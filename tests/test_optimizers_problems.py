"""Problems with deliberate behaviour (slow, crashing, killing their worker) for the optimiser tests.

They live in a module of their own, importable by name, because worker processes (spawned, and Dask's)
unpickle them by reference.  The tests at the bottom check the helpers themselves.
"""

from __future__ import annotations

import hashlib
import multiprocessing
import os
import pickle
import signal
import time
from pathlib import Path

import numpy as np
import pytest

from optimizers import Problem, QuadraticProblem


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


class KillingProblem(Problem):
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


class FailingProblem(Problem):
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


class CrashingProblem(Problem):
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


def test_helpers_are_picklable_and_deterministic(tmp_path):
    log = tmp_path / "calls.txt"
    for problem in (SlowQuadratic(3, log_path=str(log)), KillingProblem(QuadraticProblem(3), 2.0),
                    FailingProblem(QuadraticProblem(3), 2.0)):
        clone = pickle.loads(pickle.dumps(problem))
        x = np.array([0.1, 0.5, 0.9])
        assert clone.evaluate(x).fitness == problem.evaluate(x).fitness == QuadraticProblem(3).evaluate(x).fitness
    assert len(calls(log)) == 2


def test_crashing_problem_crashes_once_at_the_given_call():
    problem = CrashingProblem(QuadraticProblem(2), crash_at=1)
    problem.evaluate(np.zeros(2))
    with pytest.raises(SimulatedCrash):
        problem.evaluate(np.zeros(2))
    problem.evaluate(np.zeros(2))


def test_killing_problem_never_kills_the_main_process():
    with pytest.raises(RuntimeError, match="worker process"):
        KillingProblem(QuadraticProblem(2), 0.5).evaluate(np.array([0.7, 0.1]))


def test_failing_problem_raises_above_threshold():
    with pytest.raises(ValueError, match="deliberate"):
        FailingProblem(QuadraticProblem(2), 0.5).evaluate(np.array([0.7, 0.1]))


def test_hexapod_problem_checks_bounds_and_scenarios_up_front():
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings
    from hexapod_gym.scenario import Scenario

    one = (["flat"], EvaluationSettings(measured_cycles=1))
    with pytest.raises(ValueError, match=r"bounds\['body_height'\] = \(0, 0.1\) reach outside .* \(0.025, inf\) m"):
        HexapodProblem(*one, bounds={"body_height": (0.0, 0.1)})
    with pytest.raises(ValueError, match=r"bounds\['body_height'\] = \(-inf, 0.1\) must be finite"):
        HexapodProblem(*one, bounds={"body_height": (float("-inf"), 0.1)})
    with pytest.raises(ValueError, match=r"bounds\['foot_damping'\] must be a pair of numbers"):
        HexapodProblem(*one, bounds={"foot_damping": 5.0})
    # the initial structure slides down a 30° slope of friction 0.3: no normalisation, so no problem
    with pytest.raises(ValueError, match="initial structure does not complete scenario"):
        HexapodProblem([Scenario(slope_deg=30, friction=0.3)], EvaluationSettings(measured_cycles=1))


def test_a_real_fall_is_flagged_and_penalised_in_the_history_and_the_store(tmp_path):
    import optimizers
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings
    from optimizers.store import RunStore

    # electronics centred 5 cm below the body centre on a 7 cm high body: the body sits in the ground
    problem = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1), parameters=["foot_damping"],
                             fixed={"electronics_cog_z_offset": -0.05, "body_height": 0.07})
    path = tmp_path / "fall.sqlite"
    result = optimizers.minimize(problem, 3, optimizer="random", options={"popsize": 3}, store=path, progress=False)
    assert all("flat:fall" in f for f in result.history["flags"])
    assert result.history.fitness.between(10.0, 20.0).all()
    store = RunStore.open(path)
    records = store.evaluations()
    store.close()
    assert len(records) == 3
    assert all("flat:fall" in r.flags and 10.0 <= r.fitness <= 20.0 for r in records.values())


def test_the_hexapod_problem_refuses_vectors_of_the_wrong_length_or_type():
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings

    problem = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1))  # all 19 parameters
    x0 = problem.space.x0
    for bad in (x0[:18], np.append(x0, 0.1), x0.reshape(1, 19)):
        for method in (problem.morphology, problem.parameters, problem.evaluate):
            with pytest.raises(ValueError,
                               match=r"^x must hold 19 values, one per optimised parameter \(outer_leg_y_distance, "):
                method(bad)
    with pytest.raises(ValueError, match="x must be a vector of numbers, got dtype <U"):
        problem.morphology([str(v) for v in x0])
    assert problem.morphology(x0).to_dict() == problem.parameters(x0)
