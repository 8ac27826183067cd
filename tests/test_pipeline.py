"""One evaluation pipeline: every consumer scores a design through ``hexapod_gym.fitness``'s functions.

``evaluate``, the env's final info, the validation and the optimiser problem turn (morphology, scenario,
settings) into the same objectives and fitness, bit for bit; the chain simulate → objectives → fitness is
written once.
"""

from __future__ import annotations

import ast
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hexapod_gym  # noqa: F401  (registers the ids)
from hexapod_gym import EvaluationSettings, Morphology, Scenario, evaluate, paper_optimum
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import (
    ScenarioResult,
    reference_objectives,
    scenario_objectives,
    score_scenario,
    weighted_fitness,
)
from hexapod_gym.objectives import FLAGS, flags_of, flags_text, qualified_flags
from hexapod_gym.scenarios import WeightedScenario
from hexapod_gym.validation import validate

ROOT = Path(__file__).resolve().parents[1]
ONE_CYCLE = EvaluationSettings(measured_cycles=1)
#: The paper's optimum (walks everywhere) and a tall design on soft feet whose feet miss their targets on the 30° slope
#: (flagged ik_failure) and whose drives reach their voltage limit (flagged saturated), both penalised: both paths of
#: the scoring.
DESIGNS = {"paper": paper_optimum(), "tall": Morphology(body_height=0.2, foot_spring_stiffness=200)}


def test_weighted_fitness_is_the_weighted_sum_in_set_order():
    ws = (WeightedScenario("a", Scenario(), 2.0), WeightedScenario("b", Scenario(slope_deg=10), 1.0),
          WeightedScenario("c", Scenario(slope_deg=-10), 0.5))
    assert weighted_fitness(ws, {"a": 1.5, "b": 2.0, "c": 3.0, "unused": 99.0}) == 2 * 1.5 + 2.0 + 0.5 * 3.0
    with pytest.raises(KeyError):
        weighted_fitness(ws, {"a": 1.0})


def test_flags_have_one_vocabulary_and_one_qualified_form():
    assert FLAGS == ("fall", "diverged", "ik_failure", "saturated", "no_progress")
    assert qualified_flags("uphill30", ("fall", "ik_failure")) == ("uphill30:fall", "uphill30:ik_failure")
    assert flags_text(("flat:fall", "uphill30:no_progress")) == "flat:fall;uphill30:no_progress"


@pytest.mark.parametrize("design", sorted(DESIGNS))
def test_evaluate_the_env_the_problem_and_the_validation_agree_bit_for_bit(design):
    m = DESIGNS[design]
    scenarios = (WeightedScenario("flat", Scenario(), 2.0), WeightedScenario("uphill30", Scenario(slope_deg=30), 1.0))
    res = evaluate(m, scenarios, ONE_CYCLE)
    expected = ("flat:saturated", "uphill30:ik_failure", "uphill30:saturated") if design == "tall" else ()
    assert res.qualified_flags == expected
    ev = HexapodProblem(scenarios, ONE_CYCLE).evaluate(np.array(list(m.to_dict().values())))
    assert ev.fitness == res.multi_fitness == weighted_fitness(scenarios, res.fitness)
    steps = ev.objectives.pop("physics_steps")  # the evaluation's cost, beside the objectives
    assert ev.objectives == res.flat_record() and steps > 0
    assert ev.flags == res.qualified_flags
    table = validate(m, scenarios=[ws.scenario for ws in scenarios], settings=ONE_CYCLE).table
    candidate = table[table.structure == "candidate"].reset_index(drop=True)
    for i, ws in enumerate(scenarios):
        env = gym.make("Szabadka3-v0", slope_deg=ws.scenario.slope_deg, morphology=m, settings=ONE_CYCLE,
                       trace_in_info=False)
        env.reset(seed=0)
        done = False
        while not done:
            _, _, terminated, truncated, info = env.step(np.zeros(24, np.float32))
            done = terminated or truncated
        env.close()
        assert info["fitness"] == res.fitness[ws.name]
        assert info["objectives"] == res.objectives[ws.name].as_dict()
        assert info["reference_objectives"] == res.references[ws.name].as_dict()
        assert info["flags"] == res.flags[ws.name] == flags_of(res.objectives[ws.name])
        assert candidate.loc[i, "energy"] == res.objectives[ws.name].energy
        assert candidate.loc[i, "torque"] == res.objectives[ws.name].torque


def test_a_scenario_result_records_what_the_history_keeps():
    res = score_scenario(paper_optimum(), Scenario(), ONE_CYCLE)
    assert isinstance(res, ScenarioResult) and res.trace is None
    rec = res.record("flat")
    assert rec["flat.fitness"] == res.fitness and rec["flat.energy"] == res.objectives.energy
    assert res.qualified_flags("flat") == tuple(f"flat:{f}" for f in res.flags)
    assert scenario_objectives(Morphology(), Scenario(), ONE_CYCLE) == reference_objectives(Scenario(), ONE_CYCLE)


def _calls(name: str) -> list[str]:
    """The modules of the repository's packages that call ``name``."""
    out = []
    for path in sorted((ROOT / "hexapod_gym").rglob("*.py")) + sorted((ROOT / "optimizers").rglob("*.py")):
        tree = ast.parse(path.read_text(encoding="utf-8"))
        for node in ast.walk(tree):
            if isinstance(node, ast.Call):
                f = node.func
                if (isinstance(f, ast.Name) and f.id == name) or (isinstance(f, ast.Attribute) and f.attr == name):
                    out.append(str(path.relative_to(ROOT)))
                    break
    return out


def test_the_chain_simulate_objectives_fitness_is_written_once():
    assert _calls("objectives_from_trace") == ["hexapod_gym/fitness.py"]
    assert _calls("scenario_fitness") == ["hexapod_gym/app/cli.py", "hexapod_gym/fitness.py"]  # cli: the initial's
    assert "hexapod_gym/fitness.py" in _calls("simulate")
    assert not (ROOT / "hexapod_gym" / "data" / "fixed_parameters.csv").exists()
