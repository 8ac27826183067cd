"""The contract every optimiser plugin honours, checked for every plugin on every contract problem.

Adding a problem (the real-environment one) is one more entry in ``PROBLEMS``; adding a plugin is one more
entry in ``PLUGINS``.
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pytest

import optimizers
from optimizers import TIMING_COLUMNS, QuadraticProblem, SubspaceProblem

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "examples"))
from third_party_plugin import OnePlusLambdaES  # noqa: E402

#: plugin → (optimizer argument, small-run options).  Every registered built-in must appear here.
PLUGINS = {
    "pso": ("pso", {"popsize": 6}),
    "cmaes": ("cmaes", {"popsize": 6}),
    "ga": ("ga", {"popsize": 6}),
    "random": ("random", {"popsize": 6}),
    "ng:NGOpt": ("ng:NGOpt", {"popsize": 6}),
    "ng:DE": ("ng:DE", {"popsize": 6}),
    "third-party": (OnePlusLambdaES, {"popsize": 6}),
    "two-step": ("two-step", {"top_k": 2, "inner_options": {"popsize": 4}}),
}


def _subspace():
    base = QuadraticProblem(6, x0=np.ones(6))
    return SubspaceProblem(base, ["x1", "x3", "x4"], fixed={"x0": 0.25, "x2": 0.5, "x5": 0.75})


def _hexapod():
    """One tiny real-environment problem: four parameters, flat ground, one measured cycle."""
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings

    return HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1),
                          parameters=["body_height", "trajectory_height", "foot_damping", "inner_femur_length"])


#: problem → (factory, a budget that is a multiple of every popsize above, one that is not, an objective column).
PROBLEMS = {
    "quadratic": (lambda: QuadraticProblem(4, x0=np.ones(4)), 18, 17, "quadratic_part"),
    "subspace": (_subspace, 12, 13, "quadratic_part"),
    "hexapod": (_hexapod, 12, 7, "flat.energy"),
}


def test_every_registered_builtin_is_in_the_contract():
    from optimizers.multiobjective import is_multi_objective

    # the multi-objective plugins keep theirs on multi-objective problems (tests/test_multiobjective.py), the
    # constrained ones on constrained problems (tests/test_constraints.py), the multi-fidelity ones on problems with
    # fidelity levels (tests/test_multi_fidelity.py)
    single = {n for n in optimizers.available() if not is_multi_objective(optimizers.registry.factory(n))
              and not getattr(optimizers.registry.factory(n), "constrained", False)
              and not hasattr(optimizers.registry.factory(n), "bind_problem")}
    assert single <= set(PLUGINS)


def _run(plugin, problem, budget, seed):
    optimizer, options = PLUGINS[plugin]
    return optimizers.minimize(problem, budget, optimizer=optimizer, options=options, seed=seed, progress=False)


def _reproducible(history):
    return history.drop(columns=list(TIMING_COLUMNS))


#: Every plugin on every problem; on the hexapod (real simulations) the default job's plugin (two-step, PSO inside)
#: in the default run, the others in the slow part.
CASES = [pytest.param(plugin, name, marks=[pytest.mark.slow] if name == "hexapod" and plugin != "two-step"
                      else []) for name in PROBLEMS for plugin in PLUGINS]


@pytest.mark.parametrize("plugin, problem_name", CASES)
def test_plugin_contract(plugin, problem_name):
    make, budget_full, budget_partial, objective_column = PROBLEMS[problem_name]
    problem = make()
    space = problem.space
    runs = {(budget, seed): _run(plugin, problem, budget, seed)
            for budget, seed in ((budget_partial, 0), (budget_partial, 0), (budget_partial, 1), (budget_full, 0))}
    first = _run(plugin, problem, budget_partial, 0)

    for (budget, seed), result in runs.items():
        history = result.history
        # budget respected exactly, history in ask order
        assert result.n_evaluations == len(history) == budget
        assert list(history.index) == list(range(budget)) and history.index.name == "eval"
        assert history["generation"].is_monotonic_increasing and history["generation"].iloc[0] == 0
        # schema: every parameter (fixed ones too), every objective, fitness, flags, timings
        names = list(problem.parameters(space.x0))
        for column in [*names, objective_column, "fitness", "flags", *TIMING_COLUMNS]:
            assert column in history.columns, column
        assert (history["wall_time_s"] >= 0).all() and (history["eval_time_s"] >= 0).all()
        # every point inside the box; each recorded fitness is the problem's at that point
        xs = history[list(space.names)].to_numpy()
        assert np.all(xs >= space.lower) and np.all(xs <= space.upper)
        for x, fitness in zip(xs[:5], history["fitness"][:5]):
            assert problem.evaluate(x).fitness == fitness
        # the result describes the best evaluation
        assert result.best_fitness == history["fitness"].min()
        assert history["fitness"].iloc[result.best_eval] == result.best_fitness
        assert np.array_equal(result.best_x, xs[result.best_eval])
        assert result.best_parameters == problem.parameters(result.best_x)
        assert (result.seed, result.budget, result.stopped_early) == (seed, budget, False)
        assert isinstance(result.options, dict)
        for key, value in PLUGINS[plugin][1].items():
            assert result.options[key] == value, key

    same = runs[(budget_partial, 0)]
    assert _reproducible(same.history).equals(_reproducible(first.history)), "same seed, different history"
    other = runs[(budget_partial, 1)]
    assert not np.array_equal(other.history["fitness"].to_numpy(), same.history["fitness"].to_numpy())


@pytest.mark.parametrize("plugin", list(PLUGINS))
def test_plugin_improves_on_a_poor_start(plugin):
    problem = QuadraticProblem(4, x0=np.ones(4))  # the far corner from the optimum at 0.3 of the box
    start = problem.evaluate(problem.space.x0).fitness
    result = _run(plugin, problem, 60, seed=0)
    # at least halfway from the start to the optimum (offset 1.0) within 60 evaluations
    assert result.best_fitness < problem.offset + 0.5 * (start - problem.offset)
