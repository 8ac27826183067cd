"""Constraints as values: the hexapod's premises, the history's columns, the constrained plugins and adapters."""

from __future__ import annotations

import math

import numpy as np
import pytest

import optimizers
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.constraints import CONSTRAINTS
from hexapod_gym.diagnostics import MAX_SATURATED
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.objectives import MIN_PROGRESS
from optimizers import QuadraticProblem
from optimizers.minimize import FEASIBLE_COLUMN

CHEAP = EvaluationSettings(measured_cycles=1)


@pytest.fixture(scope="module")
def flat():
    return HexapodProblem(["flat"], CHEAP)


def test_hexapod_constraints_read_the_premises(flat):
    assert flat.constraint_names == tuple(f"flat.g_{c}" for c in CONSTRAINTS)
    walking, fallen = flat.evaluate_batch([flat.space.x0, flat.space.lower])
    g = dict(zip(flat.constraint_names, walking.constraints))
    assert walking.feasible and not walking.flags
    assert g["flat.g_fall"] == 0.0 and g["flat.g_ik_failure"] == 0.0
    assert g["flat.g_saturated"] == walking.objectives["flat.saturated"] - MAX_SATURATED
    assert g["flat.g_progress"] < 0
    # the box's lower corner falls: its fall value is the fall penalty's factor, and progress is short
    g = dict(zip(flat.constraint_names, fallen.constraints))
    assert "flat:fall" in fallen.flags and not fallen.feasible
    assert 1.0 <= g["flat.g_fall"] <= 2.0
    assert fallen.fitness == CHEAP.fall_penalty * g["flat.g_fall"]
    assert "flat:no_progress" in fallen.flags and g["flat.g_progress"] > 0  # the no_progress rule, ≤ 0 form
    assert g["flat.g_progress"] <= MIN_PROGRESS  # min_progress − progress, progress ≥ 0 here
    assert all(math.isfinite(v) for v in fallen.constraints)


def test_constrained_ga_is_told_constraints_and_the_history_records_them():
    problem = QuadraticProblem(3, first_at_least=0.6)
    result = optimizers.minimize(problem, 60, optimizer="cga", options={"popsize": 10}, seed=1, progress=False)
    h = result.history
    assert list(h["feasible"]) == [float(g <= 0) for g in h["first_at_least"]]
    # the unconstrained optimum (u_0 = 0.3) is infeasible: the GA that reads G ends among feasible designs
    last = h[h["generation"] == h["generation"].max()]
    assert last["feasible"].mean() > h[h["generation"] == 0]["feasible"].mean()
    plain = optimizers.minimize(problem, 60, optimizer="ga", options={"popsize": 10}, seed=1, progress=False)
    assert "feasible" in plain.history  # recorded for any plugin; only cga is told
    assert not h.equals(plain.history)


def test_constrained_plugin_needs_constraints():
    with pytest.raises(ValueError, match="reads constraints; the problem has none"):
        optimizers.minimize(QuadraticProblem(3), 10, optimizer="cga", progress=False)
    opt = optimizers.create("cga", QuadraticProblem(3, first_at_least=0.5).space, popsize=4)
    xs = opt.ask()
    with pytest.raises(ValueError, match="needs 4 rows of finite constraint values"):
        opt.tell(xs, [1.0] * 4)
    plain = optimizers.create("ga", QuadraticProblem(3).space, popsize=4)
    with pytest.raises(ValueError, match="does not read constraints"):
        plain.tell(plain.ask(), [1.0] * 4, constraints=[[0.0]] * 4)


def test_optuna_sampler_gets_the_constraints():
    problem = QuadraticProblem(2, first_at_least=0.6)
    result = optimizers.minimize(problem, 16, optimizer="optuna:TPESampler",
                                 options={"popsize": 4, "constraints": True}, seed=0, progress=False)
    opt_state = result.history
    assert FEASIBLE_COLUMN in opt_state
    with pytest.raises(ValueError, match="option 'constraints' needs a sampler that handles constraints; valid: "):
        optimizers.minimize(problem, 4, optimizer="optuna:RandomSampler", options={"constraints": True},
                            progress=False)


def test_optuna_plugin_sets_each_trial_constraint():
    from optimizers.optuna_plugin import OptunaOptimizer

    problem = QuadraticProblem(2, first_at_least=0.6)
    opt = OptunaOptimizer(problem.space, 0, sampler="TPESampler", popsize=3, constraints=True)
    xs = opt.ask()
    G = [[problem.evaluate(x).constraints[0]] for x in xs]
    opt.tell(xs, [problem.evaluate(x).fitness for x in xs], constraints=G)
    assert [t.constraints for t in opt.study.trials] == [{"0": g[0]} for g in G]


def test_pymoo_adapter_gives_g():
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.optimize import minimize

    from optimizers.integrations.pymoo import PymooProblem

    base = QuadraticProblem(2, first_at_least=0.6)
    with PymooProblem(base, constraints=True) as problem:
        assert problem.n_ieq_constr == 1
        res = minimize(problem, GA(pop_size=10), ("n_eval", 60), seed=1)
    assert base.space.to_unit(res.X)[0] >= 0.6  # the constrained optimum, not the unconstrained 0.3
    with pytest.raises(ValueError, match="needs a problem with constraint_names"):
        PymooProblem(QuadraticProblem(2), constraints=True)


def test_ioh_adapter_adds_hidden_constraints():
    from optimizers.integrations.ioh import IOHProblem

    adapter = IOHProblem(QuadraticProblem(2, first_at_least=0.6), constraints=True)
    assert adapter.ioh.constraints.n() == 1
    inside, outside = np.array([0.7, 0.2]), np.array([0.1, 0.2])
    assert adapter(inside) == adapter.problem.evaluate(inside).fitness  # HIDDEN: y is not penalised
    assert adapter(outside) == adapter.problem.evaluate(outside).fitness
    best_x, _ = adapter.run("cga", budget=20, options={"popsize": 5}, seed=0)
    assert best_x.shape == (2,)


def test_optuna_adapter_constraints_by_name():
    import optuna

    from optimizers.integrations.optuna import OptunaProblem

    problem = OptunaProblem(QuadraticProblem(2, first_at_least=0.6), constraints=True)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=0))
    study.optimize(problem, n_trials=4)
    assert all(set(t.constraints) == {"first_at_least"} for t in study.trials)
    assert problem.evaluate_constraints({"x0": 0.7, "x1": 0.2}) == {"first_at_least": pytest.approx(0.6 - 0.7)}


def test_pareto_constraints_need_an_optimiser_that_reads_them(tmp_path, capsys):
    from hexapod_gym.app.cli import main

    assert main(["pareto", "--constraints", "--optimizer", "mo-random", "--budget", "4", "--out",
                 str(tmp_path / "run")]) == 2
    assert "--constraints: optimizer 'mo-random' does not read constraints; valid: nsga2" in capsys.readouterr().err
    assert not (tmp_path / "run").exists()


@pytest.mark.slow
def test_constrained_pareto_front_holds_only_feasible_designs(tmp_path):
    import json

    import pandas as pd

    from hexapod_gym.app.cli import main

    out = tmp_path / "run"
    assert main(["pareto", "--constraints", "--budget", "8", "--population", "4", "--scenario", "flat", "--cycles",
                 "1", "--executor", "serial", "--quiet", "--no-figures", "--out", str(out)]) == 0
    summary = json.loads((out / "summary.json").read_text())
    assert summary["options"]["constraints"] is True and summary["front_of"] == "feasible evaluations"
    history = pd.read_csv(out / "history.csv", index_col=0)
    assert summary["n_feasible"] == int((history["feasible"] == 1).sum())
    front = pd.read_csv(out / "front.csv", index_col=0)
    assert len(front) and (front["feasible"] == 1).all()
