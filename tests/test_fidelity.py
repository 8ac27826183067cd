"""The named fidelity levels: their table, the conflicts they refuse, their cost in physics steps, and the same level
through the problem, ``minimize``, the adapters and the command line."""

import json
from dataclasses import replace

import numpy as np
import pandas as pd
import pytest

from hexapod_gym.app.cli import main
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.fidelity import DEFAULT_FIDELITY, FIDELITIES, FLAT_AS_SET, Fidelity, fidelity_level
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.scenarios import PAPER_SET
from optimizers import minimize

SIM = DEFAULT_CONSTANTS.simulation
#: A cheap level for the tests: flat ground, one measured cycle, discrete at 2 ms.
CHEAP = Fidelity("cheap", "discrete", 0.002, 1, ["flat"])


def planned_steps(level: Fidelity) -> int:
    """The physics steps of one completed run at ``level``: settle, warm-up and measured cycles over the step."""
    seconds = SIM.settle_s + (SIM.warmup_cycles + level.measured_cycles) * SIM.cycle_period_s
    return round(seconds / level.timestep)


def exit_code(argv) -> int:
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def test_the_default_level_is_the_default_settings():
    level = FIDELITIES[DEFAULT_FIDELITY]
    assert (level.integrator, level.timestep, level.measured_cycles) == (SIM.integrator, SIM.timestep,
                                                                         SIM.measured_cycles)
    assert level.scenarios == PAPER_SET
    assert all(f.reason for f in FIDELITIES.values())
    # each named level is a different simulation (no two entries alike)
    keys = {(f.integrator, f.timestep, f.measured_cycles, f.scenarios) for f in FIDELITIES.values()}
    assert len(keys) == len(FIDELITIES)


def test_a_bad_level_is_a_one_line_error_naming_the_parameter_and_the_valid_names():
    for bad in ("lo", "", None, 3):
        with pytest.raises(ValueError) as exc:
            fidelity_level(bad)
        text = str(exc.value)
        assert "\n" not in text and text.startswith("fidelity ") and all(repr(n) in text for n in FIDELITIES)
    with pytest.raises(ValueError, match="^fidelity 'lo' is unknown"):
        HexapodProblem(fidelity="lo")
    with pytest.raises(ValueError, match="integrator"):
        Fidelity("x", "verlet", 0.001, 1)
    with pytest.raises(ValueError, match="measured_cycles"):
        Fidelity("x", "discrete", 0.001, 0)


@pytest.mark.parametrize("kwargs, named", [
    (dict(settings=EvaluationSettings(measured_cycles=3)), "measured_cycles"),
    (dict(scenarios=PAPER_SET), "scenarios"),
    (dict(settings=EvaluationSettings(constants=replace(DEFAULT_CONSTANTS, simulation=replace(SIM, timestep=0.001)))),
     "timestep"),
    (dict(settings=EvaluationSettings(constants=replace(DEFAULT_CONSTANTS, simulation=replace(SIM, integrator="RK4")))),
     "integrator"),
])
def test_a_level_and_a_conflicting_setting_are_refused(kwargs, named):
    with pytest.raises(ValueError, match=f"fidelity 'cheap' sets .*{named}.*conflicts") as exc:
        HexapodProblem(fidelity=CHEAP, **kwargs)
    assert "\n" not in str(exc.value)


def test_a_setting_equal_to_the_level_s_is_no_conflict():
    problem = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1), fidelity=CHEAP)
    assert problem.settings.constants.simulation.integrator == "discrete"
    assert problem.settings.constants.simulation.timestep == 0.002
    assert problem.describe()["fidelity"]["name"] == "cheap"


def test_a_level_at_the_default_step_is_the_plain_problem_bit_for_bit():
    own = HexapodProblem(fidelity=Fidelity("flat1", SIM.integrator, SIM.timestep, 1, ["flat"]))
    plain = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1))
    x = plain.space.from_unit(np.full(plain.space.dim, 0.4))
    assert own.evaluate(x).fitness == plain.evaluate(x).fitness


def test_each_evaluation_counts_its_physics_steps():
    problem = HexapodProblem(fidelity=CHEAP)
    x0 = problem.evaluate(problem.space.x0)
    assert x0.fitness == 3.0  # the normalisation is at the same level
    assert x0.objectives["physics_steps"] == planned_steps(CHEAP)
    finer = HexapodProblem(fidelity=replace(CHEAP, timestep=0.001)).evaluate(problem.space.x0)
    assert finer.objectives["physics_steps"] == 2 * x0.objectives["physics_steps"]
    two = HexapodProblem(fidelity=replace(CHEAP, scenarios=["flat", "uphill30"])).evaluate(problem.space.x0)
    assert two.objectives["physics_steps"] == 2 * planned_steps(CHEAP)


def test_flat_as_a_set_keeps_the_set_s_scale():
    assert sum(ws.weight for ws in FLAT_AS_SET) == sum(ws.weight for ws in PAPER_SET)
    problem = HexapodProblem(fidelity=replace(CHEAP, scenarios=FLAT_AS_SET))
    assert problem.evaluate(problem.space.x0).fitness == 12.0


def test_minimize_records_the_physics_steps_of_every_evaluation():
    problem = HexapodProblem(fidelity=CHEAP)
    result = minimize(problem, 3, optimizer="random", seed=1)
    steps = result.history["physics_steps"]
    assert len(steps) == 3 and (steps > 0).all() and (steps <= planned_steps(CHEAP)).all()


def test_the_adapters_evaluate_at_the_problem_s_level():
    from optimizers.integrations.ioh import IOHProblem
    from optimizers.integrations.optuna import OptunaProblem
    from optimizers.integrations.pymoo import PymooProblem

    problem = HexapodProblem(fidelity=CHEAP)
    x = problem.space.from_unit(np.full(problem.space.dim, 0.6))
    expected = problem.evaluate(x).fitness
    assert expected != HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1)).evaluate(x).fitness
    assert OptunaProblem(problem).evaluate(problem.space.as_dict(x)) == expected
    assert IOHProblem(problem)(x) == expected
    out = {}
    PymooProblem(problem)._evaluate(np.array([x]), out)
    assert out["F"][0][0] == expected


def test_the_command_line_runs_at_a_named_level(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["optimize", "--fidelity", "low", "--optimizer", "random", "--budget", "2", "--executor", "serial",
                 "--no-figures", "--quiet", "--out", str(run)]) == 0
    summary = json.loads((run / "summary.json").read_text())
    history = pd.read_csv(run / "history.csv")
    level = FIDELITIES["low"]
    assert summary["fidelity"]["name"] == "low"
    assert summary["fidelity"]["integrator"] == level.integrator
    assert summary["physics_steps"] == history["physics_steps"].sum() > 0
    assert json.loads((run / "config.json").read_text())["fidelity"] == "low"
    capsys.readouterr()
    assert exit_code(["optimize", "--resume", str(run), "--fidelity", "low"]) == 2
    assert "--fidelity cannot be given with it" in capsys.readouterr().err


@pytest.mark.parametrize("args, text", [
    (["--fidelity", "nope"], "fidelity 'nope' is unknown; valid: 'converged'"),
    (["--fidelity", "low", "--cycles", "3"], "fidelity 'low' sets measured_cycles=1"),
    (["--fidelity", "low", "--scenario", "flat"], "fidelity 'low' sets the scenarios"),
])
def test_the_command_line_refuses_a_bad_or_conflicting_level(tmp_path, capsys, args, text):
    code = exit_code(["optimize", *args, "--budget", "2", "--no-figures", "--quiet", "--out", str(tmp_path / "run")])
    err = capsys.readouterr().err
    assert code == 2 and text in err and len(err.strip().splitlines()) == 1
    assert not (tmp_path / "run").exists()
