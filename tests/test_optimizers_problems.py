"""The test helpers' problems (``helpers.py``) behave as their docstrings say."""

from __future__ import annotations

import pickle

import numpy as np
import pytest

from optimizers import QuadraticProblem

from helpers import CrashingProblem, FailingProblem, KillingProblem, SimulatedCrash, SlowQuadratic, calls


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
