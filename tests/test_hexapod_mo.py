"""The hexapod multi-objective problem: Eq. 12's objectives as a vector, penalties on every objective."""

from __future__ import annotations

import pytest

from hexapod_gym.app.mo_problem import HexapodMOProblem
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import EvaluationSettings, reference_objectives
from hexapod_gym.scenarios import scenario_by_name
from optimizers import Evaluation

SETTINGS = EvaluationSettings(measured_cycles=1)
SCENARIOS = [("flat", 2.0), "uphill30"]


@pytest.fixture(scope="module")
def problem():
    return HexapodMOProblem(SCENARIOS, SETTINGS)


def test_the_initial_structure_scores_the_sum_of_the_weights_on_every_objective(problem):
    ev = problem.evaluate(problem.space.x0)
    assert problem.objective_names == ("energy", "rotation", "torque") and problem.n_objectives == 3
    assert ev.values == pytest.approx((3.0, 3.0, 3.0), abs=1e-12)  # 2·1 + 1 each
    assert ev.fitness == pytest.approx(9.0, abs=1e-12)  # Eq. 13 on this set: 2·3 + 3


def test_dexterity_adds_to_every_objective_and_a_fall_puts_its_penalty_on_every_objective(problem, monkeypatch):
    refs = {n: reference_objectives(scenario_by_name(n).scenario, SETTINGS) for n in ("flat", "uphill30")}

    # flat walks at twice the initial energy, rotation, torque with f_d = 0.5; uphill30 falls
    def fake(self, points, *, threads=1):
        objectives = {f"flat.{o}": 2.0 * getattr(refs["flat"], o) for o in ("energy", "rotation", "torque")}
        objectives.update({"flat.dexterity": 0.5, "flat.fitness": 6.5, "uphill30.fitness": 13.0,
                           "uphill30.dexterity": 0.0, "uphill30.energy": 1.0, "uphill30.rotation": 1.0,
                           "uphill30.torque": 1.0})
        return [Evaluation(26.0, objectives, ("flat:ik_failure", "uphill30:fall")) for _ in points]

    monkeypatch.setattr(HexapodProblem, "evaluate_batch", fake)
    ev = problem.evaluate(problem.space.x0)
    # flat: 2·(2 + 0.5) = 5 on each objective; uphill30 fell: its penalty 13 on each
    assert ev.values == pytest.approx((18.0, 18.0, 18.0), abs=1e-12)
    assert ev.fitness == 26.0 and ev.flags == ("flat:ik_failure", "uphill30:fall")
    assert ev.objectives["flat.torque_normalised"] == pytest.approx(2.5)
    assert ev.objectives["uphill30.energy_normalised"] == 13.0


def test_bad_objectives_are_refused():
    with pytest.raises(ValueError, match="objectives must be two or more distinct names"):
        HexapodMOProblem(["flat"], SETTINGS, objectives=("energy",))
    with pytest.raises(ValueError, match="objectives must be two or more distinct names"):
        HexapodMOProblem(["flat"], SETTINGS, objectives=("energy", "speed"))


def test_every_objective_it_offers_is_recorded_per_scenario_by_the_scalar_problem():
    from hexapod_gym.app.mo_problem import MO_OBJECTIVES
    from hexapod_gym.fitness import RECORDED_OBJECTIVES

    assert set(MO_OBJECTIVES) <= set(RECORDED_OBJECTIVES)


def test_a_batch_is_one_batch_of_the_scalar_problem_and_equals_its_points_alone(problem, monkeypatch):
    import numpy as np

    space = problem.space
    points = [space.x0, space.lower + 0.4 * (space.upper - space.lower)]
    alone = [problem.evaluate(x) for x in points]
    calls = []
    scalar_batch = HexapodProblem.evaluate_batch

    def recording(self, pts, *, threads=1):
        calls.append((len(pts), threads))
        return scalar_batch(self, pts, threads=threads)

    monkeypatch.setattr(HexapodProblem, "evaluate_batch", recording)
    batch = problem.evaluate_batch(points, threads=2)
    assert calls == [(2, 2)]
    for a, b in zip(alone, batch):
        assert a.values == b.values and a.fitness == b.fitness and a.objectives == b.objectives
    assert np.isfinite(batch[1].values).all()
