"""Multi-objective optimisation: dominance and hypervolume on fronts worked out by hand, and the plugin
contract (exact budget, same seed → same history, resume after a crash and after SIGKILL) for every
multi-objective plugin on the DTLZ2 stand-in."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

import optimizers
from optimizers import TIMING_COLUMNS, Evaluation, QuadraticProblem, RunStore
from optimizers.multiobjective import (
    DTLZ2Problem,
    MultiObjectiveOptimizer,
    dominates,
    hypervolume,
    is_multi_objective,
    knee_point,
    non_dominated,
    non_dominated_sort,
)

from stop_points import child_code, wait_for_stop

TESTS = Path(__file__).resolve().parent

#: every multi-objective plugin → small-run options (popsize 6: budget 17 ends in a partial generation;
#: MOEA/D's population is the number of directions that fit, 6 for two objectives)
MO_PLUGINS = {"nsga2": {"popsize": 6}, "nsga3": {"popsize": 6}, "smsemoa": {"popsize": 6},
              "moead": {"popsize": 6, "n_neighbors": 3}, "mo-random": {"popsize": 6}}


class SimulatedCrash(BaseException):  # not an Exception: the executors record those as failed evaluations
    pass


class SlowDTLZ2(DTLZ2Problem):
    """DTLZ2 that sleeps ``sleep_s`` per evaluation, logs each call, and raises :class:`SimulatedCrash` at
    call number ``crash_at`` (serial runs; none of it is part of ``describe()``)."""

    def __init__(self, dim=6, n_objectives=2, *, sleep_s=0.0, log_path=None, crash_at=None):
        super().__init__(dim, n_objectives)
        self.sleep_s, self.log_path, self.crash_at, self.n_calls = sleep_s, log_path, crash_at, 0

    def evaluate(self, x):
        if self.crash_at is not None and self.n_calls == self.crash_at:
            raise SimulatedCrash(f"crash at evaluation {self.n_calls}")
        self.n_calls += 1
        if self.sleep_s:
            time.sleep(self.sleep_s)
        if self.log_path is not None:
            with open(self.log_path, "a") as f:
                f.write(repr(np.asarray(x).tolist()) + "\n")
        return super().evaluate(x)

    def describe(self):
        return {**super().describe(), "class": "DTLZ2Problem"}


def _calls(path) -> int:
    return len(Path(path).read_text().splitlines()) if Path(path).exists() else 0


# ---------------------------------------------------------------------------------------------- dominance
def test_dominance_by_hand():
    assert dominates([1, 2], [1, 3])  # equal in one, better in the other
    assert dominates([0, 0, 0], [1, 1, 1])
    assert not dominates([1, 2], [1, 2])  # equal points do not dominate each other
    assert not dominates([1, 3], [2, 2]) and not dominates([2, 2], [1, 3])  # a trade-off
    F = np.array([[1, 1], [2, 2], [3, 3], [0, 4], [1, 4], [1, 1]])
    # (1,1) twice and (0,4) are non-dominated; (2,2) and (1,4) are dominated only by rank-0 points;
    # (3,3) by (2,2) as well
    assert non_dominated(F).tolist() == [True, False, False, True, False, True]
    assert non_dominated_sort(F).tolist() == [0, 1, 2, 0, 1, 0]


def test_hypervolume_2d_by_hand():
    # staircase (1,3), (2,2), (3,1) up to (4,4): slabs 1×1 + 1×2 + 1×3 = 6; the dominated (2.5, 2.5), a
    # duplicate, a point on the reference boundary and one beyond it add nothing
    F = [[1, 3], [2, 2], [3, 1]]
    assert hypervolume(F, [4, 4]) == pytest.approx(6.0, abs=1e-12)
    more = F + [[2.5, 2.5], [2, 2], [4, 0], [5, 0.5]]
    assert hypervolume(more, [4, 4]) == pytest.approx(6.0, abs=1e-12)
    assert hypervolume([[1, 1]], [3, 2]) == pytest.approx(2.0)
    assert hypervolume(np.empty((0, 2)), [1, 1]) == 0.0


def test_hypervolume_3d_by_hand():
    ref = [2, 2, 2]
    assert hypervolume([[0.5, 1, 1.5]], ref) == pytest.approx(1.5 * 1 * 0.5)
    # A = (0,0,1): box 2·2·1 = 4; B = (1,1,0): 1·1·2 = 2; overlap [1,2]³ = 1 → 5; C = (1.5,1.5,1.5) ≻ by B
    assert hypervolume([[0, 0, 1], [1, 1, 0]], ref) == pytest.approx(5.0)
    assert hypervolume([[0, 0, 1], [1, 1, 0], [1.5, 1.5, 1.5], [3, 0, 0]], ref) == pytest.approx(5.0)


def test_knee_point_is_the_front_point_nearest_the_ideal_after_scaling():
    # scaled to [0, 1] per objective: (0,1), (0.1,0.1), (1,0); the dominated (2, 2) is never the knee
    assert knee_point([[0, 10], [1, 1], [10, 0], [2, 2]]) == 1
    assert knee_point([[0, 10], [2, 2], [1, 1], [10, 0]]) == 2


# ---------------------------------------------------------------------------------------------- the core
def test_evaluation_values_must_be_finite_and_the_problem_counts_objectives():
    assert Evaluation(1.0, values=(1, 2)).values == (1.0, 2.0)
    with pytest.raises(ValueError, match="objective values must be finite"):
        Evaluation(1.0, values=(1.0, float("nan")))
    assert QuadraticProblem(3).n_objectives == 1 and DTLZ2Problem(6, 3).n_objectives == 3
    assert "objectives" not in QuadraticProblem(3).describe()  # single-objective stores resume as before


def test_a_multi_objective_plugin_refuses_a_single_objective_problem():
    with pytest.raises(ValueError, match="'nsga2' is multi-objective; the problem has one objective"):
        optimizers.minimize(QuadraticProblem(3), 10, optimizer="nsga2", progress=False)


def test_a_scalar_plugin_on_a_multi_objective_problem_minimises_the_fitness_and_records_the_vector():
    problem = DTLZ2Problem(6, 2)
    result = optimizers.minimize(problem, 12, optimizer="pso", options={"popsize": 6}, progress=False)
    h = result.history
    for x, f1, f2, fitness in zip(h[list(problem.space.names)].to_numpy(), h["f1"], h["f2"], h["fitness"]):
        ev = problem.evaluate(x)
        assert (f1, f2, fitness) == (*ev.values, ev.fitness)


def test_the_front_kept_by_the_plugin_is_the_non_dominated_set_of_the_history():
    problem = DTLZ2Problem(6, 3)
    seen = {}

    def keep(info):
        seen["front"] = info.optimizer.front()

    result = optimizers.minimize(problem, 60, optimizer="mo-random", options={"popsize": 12}, callback=keep,
                                 progress=False)
    F = result.history[["f1", "f2", "f3"]].to_numpy()
    brute = [i for i in range(len(F)) if not any(dominates(F[j], F[i]) for j in range(len(F)))]
    xs, values = seen["front"]
    assert sorted(map(tuple, values)) == sorted(map(tuple, F[brute]))
    X = result.history[list(problem.space.names)].to_numpy()
    assert sorted(map(tuple, xs)) == sorted(map(tuple, X[brute]))


# ---------------------------------------------------------------------------------------------- the contract
def test_every_multi_objective_builtin_is_in_the_contract():
    # the built-ins of the multi-objective modules (importing every plugin module costs seconds: nevergrad, cma)
    mo = {n for n, where in optimizers.registry.BUILTIN.items() if where.startswith("optimizers.mo_")}
    assert mo == set(MO_PLUGINS) and mo <= set(optimizers.available())
    assert all(is_multi_objective(optimizers.registry.factory(n)) for n in mo)
    assert all(issubclass(optimizers.registry.factory(n), MultiObjectiveOptimizer) for n in mo)
    assert not is_multi_objective(optimizers.registry.factory("random"))


def _run(name, problem, budget, seed, **kwargs):
    return optimizers.minimize(problem, budget, optimizer=name, options=MO_PLUGINS[name], seed=seed,
                               progress=False, **kwargs)


def _reproducible(result):
    return result.history.drop(columns=list(TIMING_COLUMNS))


@pytest.mark.parametrize("n_objectives", [2, 3])
@pytest.mark.parametrize("name", list(MO_PLUGINS))
def test_mo_plugin_contract(name, n_objectives):
    problem = DTLZ2Problem(6, n_objectives)
    names = list(problem.objective_names)
    a, b, other = (_run(name, problem, 17, seed) for seed in (0, 0, 1))
    full = _run(name, problem, 24, 0)
    for result, budget in ((a, 17), (full, 24)):
        h = result.history
        assert result.n_evaluations == len(h) == budget and list(h.index) == list(range(budget))
        X = h[list(problem.space.names)].to_numpy()
        assert np.all(X >= 0) and np.all(X <= 1)
        for x, row in zip(X[:4], h[names].to_numpy()):
            assert tuple(row) == problem.evaluate(x).values
    assert _reproducible(a).equals(_reproducible(b)), "same seed, different history"
    assert not np.array_equal(a.history[names].to_numpy(), other.history[names].to_numpy())


@pytest.mark.parametrize("name", list(MO_PLUGINS))
def test_mo_plugin_resumes_after_a_crash_mid_generation(name, tmp_path):
    path, log = tmp_path / "run.db", tmp_path / "calls.txt"
    with pytest.raises(SimulatedCrash):
        _run(name, SlowDTLZ2(crash_at=9), 17, 3, store=path)
    with RunStore.open(path) as store:
        assert store.count() == 9 and store.latest_checkpoint().generation == 0
    resumed = optimizers.resume(path, SlowDTLZ2(log_path=str(log)), progress=False)
    assert _calls(log) == 17 - 9  # nothing evaluated twice, nothing lost
    assert _reproducible(resumed).equals(_reproducible(_run(name, DTLZ2Problem(), 17, 3)))


@pytest.mark.parametrize("name", list(MO_PLUGINS))
def test_mo_plugin_resumes_after_sigkill(name, tmp_path):
    path, log, budget = tmp_path / "run.db", tmp_path / "calls.txt", 30
    code = child_code(10, str(TESTS),  # the child blocks once 10 evaluations are stored (stop_points.py)
                      "import optimizers\nfrom test_multiobjective import SlowDTLZ2, MO_PLUGINS\n"
                      f"optimizers.minimize(SlowDTLZ2(), {budget}, optimizer={name!r}, "
                      f"options=MO_PLUGINS[{name!r}], seed=3, store={str(path)!r}, progress=False)\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_stop(proc)
    os.kill(proc.pid, signal.SIGKILL)
    proc.communicate(timeout=60)
    assert proc.returncode == -signal.SIGKILL
    with RunStore.open(path) as store:
        done = store.count()
    assert done == 10
    resumed = optimizers.resume(path, SlowDTLZ2(log_path=str(log)), progress=False)
    assert _calls(log) == budget - done
    assert _reproducible(resumed).equals(_reproducible(_run(name, DTLZ2Problem(), budget, 3)))
