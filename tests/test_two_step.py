"""The two-step convergence-rate strategy and the convergence rate itself."""

import numpy as np
import pandas as pd
import pytest

from optimizers import QuadraticProblem, minimize
from optimizers.convergence import convergence_rate
from optimizers.two_step import TwoStep

#: 19 variables; only four matter, with different strengths (found by 20 of 20 seeds of 400 uniform samples).
INFLUENTIAL = {"x3": 10.0, "x7": 8.0, "x11": 6.0, "x15": 4.0}


def _problem(x0=0.9):
    w = np.zeros(19)
    for name, strength in INFLUENTIAL.items():
        w[int(name[1:])] = strength
    optimum = np.random.default_rng(0).uniform(0.2, 0.8, 19)
    return QuadraticProblem(19, weights=w, optimum=optimum, x0=np.full(19, x0))


def test_cr_on_uniform_samples_ranks_the_influential_variables_first():
    q = _problem()
    X = np.random.default_rng(1).uniform(0, 1, (400, 19))
    hist = pd.DataFrame(X, columns=q.space.names)
    hist["fitness"] = [q.evaluate(x).fitness for x in X]
    cr = convergence_rate(hist, q.space).sort_values(ascending=False)
    assert set(cr.index[:4]) == set(INFLUENTIAL)
    assert cr.index[0] == "x3"  # the strongest first
    assert cr.iloc[4:].abs().max() < 0.2  # the others: no convergence to speak of


@pytest.mark.parametrize("seed", [0, 1, 2])
def test_cr_of_a_pso_history_puts_the_strongest_on_top(seed):
    q = _problem()
    r = minimize(q, 400, optimizer="pso", options={"popsize": 20}, seed=seed, progress=False)
    cr = convergence_rate(r.history, q.space).sort_values(ascending=False)
    assert set(cr.index[:4]) >= {"x3", "x7"}


def test_cr_pooling_and_edge_cases():
    q = _problem()
    rng = np.random.default_rng(2)
    runs = []
    for _ in range(3):
        X = rng.uniform(0, 1, (100, 19))
        h = pd.DataFrame(X, columns=q.space.names)
        h["fitness"] = [q.evaluate(x).fitness for x in X]
        runs.append(h)
    mean = convergence_rate(runs, q.space, pool="mean")
    concat = convergence_rate(runs, q.space, pool="concat")
    assert mean.idxmax() == concat.idxmax() == "x3"
    const = runs[0].copy()
    const["x5"] = 0.5  # never varied: no measurable CR
    assert convergence_rate(const, q.space)["x5"] == 0.0
    with pytest.raises(ValueError, match="lacks column"):
        convergence_rate(runs[0].drop(columns=["x2"]), q.space)
    with pytest.raises(ValueError, match="pool 'max' is unknown"):
        convergence_rate(runs[0], q.space, pool="max")


def _run(budget=240, seed=0, **options):
    q = _problem()
    options.setdefault("inner_options", {"popsize": 16})
    return q, minimize(q, budget, optimizer="two-step", options=options, seed=seed, progress=False)


def test_two_step_respects_the_budget_and_splits_it():
    q, r = _run(241)
    assert len(r.history) == 241 and r.n_evaluations == 241
    rep = r.extra
    assert rep["phase_evaluations"] == {"pilot": [0, 80], "step1": [80, 160], "step2": [160, 241]}
    assert len(rep["groups"]["step1"]) == 10
    assert r.best_fitness < q.evaluate(q.space.x0).fitness


def test_no_parameter_moves_outside_its_phase():
    q, r = _run(240, seed=3)
    rep, h = r.extra, r.history
    names = list(q.space.names)
    x0 = dict(zip(names, q.space.x0))
    lo, hi = rep["phase_evaluations"]["step1"]
    step1 = h.iloc[lo:hi]
    for n in names:
        if n not in rep["groups"]["step1"]:
            assert (step1[n] == x0[n]).all(), n  # held at the initial value
    best1 = rep["phase_best"]["step1"]["parameters"]
    lo, hi = rep["phase_evaluations"]["step2"]
    step2 = h.iloc[lo:hi]
    for n in names:
        if n not in rep["groups"]["step2"]:
            assert (step2[n] == best1[n]).all(), n  # held at step 1's best
    # the default carry-overs: the highest-CR parameter and the lowest-CR step-1 parameter
    assert rep["groups"]["carry_over"] == [rep["groups"]["step1"][0], rep["groups"]["step1"][-1]]
    assert set(rep["groups"]["step2"]) == (set(names) - set(rep["groups"]["step1"])) | set(rep["groups"]["carry_over"])


def test_fixed_initial_values_may_lie_outside_the_box():
    # x0 outside the box for a non-optimised parameter stays exactly there in step 1 (the paper's semantics)
    q = QuadraticProblem(6, weights=[5, 4, 3, 0, 0, 0], x0=[0.5, 0.5, 0.5, 1.5, -0.2, 0.5])
    r = minimize(q, 60, optimizer="two-step", options={"top_k": 3, "carry_over": "none", "inner": "random",
                                                      "inner_options": {"popsize": 5}}, seed=0, progress=False)
    lo, hi = r.extra["phase_evaluations"]["step1"]
    fixed = [n for n in q.space.names if n not in r.extra["groups"]["step1"]]
    for n in fixed:
        assert (r.history.iloc[lo:hi][n] == q.space.x0[q.space.names.index(n)]).all()


def test_explicit_carry_over_and_pilot_history(tmp_path):
    q = _problem()
    X = np.random.default_rng(4).uniform(0, 1, (400, 19))
    hist = pd.DataFrame(X, columns=q.space.names)
    hist["fitness"] = [q.evaluate(x).fitness for x in X]
    path = tmp_path / "pilot.csv"
    hist.to_csv(path, index=False)
    r = minimize(q, 100, optimizer="two-step", seed=0, progress=False,
                 options={"pilot_history": str(path), "carry_over": "x3", "inner_options": {"popsize": 10}})
    rep = r.extra
    assert "pilot" not in rep["phase_evaluations"]
    assert rep["phase_evaluations"] == {"step1": [0, 50], "step2": [50, 100]}
    assert rep["groups"]["carry_over"] == ["x3"] and "x3" in rep["groups"]["step2"]
    assert set(rep["groups"]["step1"][:4]) == set(INFLUENTIAL)
    # a carry-over that the ranking leaves out of step 1 is a step-2 parameter anyway: no late failure
    r = minimize(q, 100, optimizer="two-step", seed=0, progress=False,
                 options={"pilot_history": str(path), "carry_over": "x3,x18", "inner_options": {"popsize": 10}})
    assert "x18" not in r.extra["groups"]["step1"] and "x18" in r.extra["groups"]["step2"]
    assert r.extra["groups"]["carry_over"] == ["x3"]


def test_unknown_carry_over_fails_before_any_evaluation():
    q = _problem()
    calls = []
    original = q.evaluate
    q.evaluate = lambda x: calls.append(1) or original(x)
    with pytest.raises(ValueError, match=r"'carry_over' names unknown parameter\(s\) 'body_heigth'"):
        minimize(q, 60, optimizer="two-step", options={"carry_over": "x3,body_heigth"}, progress=False)
    assert calls == []


def test_bad_options_are_named():
    q = _problem()
    with pytest.raises(ValueError, match="'top_k' must be below the number of parameters"):
        TwoStep(q.space, 0, budget=100, top_k=19)
    with pytest.raises(ValueError, match="unknown optimiser 'nope'"):
        TwoStep(q.space, 0, budget=100, inner="nope")
    with pytest.raises(ValueError, match="budget is required"):
        TwoStep(q.space, 0)
    with pytest.raises(ValueError, match="too small"):
        TwoStep(q.space, 0, budget=2)
    with pytest.raises(ValueError, match="pso: unknown option"):
        TwoStep(q.space, 0, budget=100, inner_options={"swarm": 3})


def test_same_seed_same_history():
    _, a = _run(150, seed=5)
    _, b = _run(150, seed=5)
    cols = [c for c in a.history.columns if c not in ("wall_time_s", "eval_time_s")]
    pd.testing.assert_frame_equal(a.history[cols], b.history[cols])


def test_phases_of_fewer_than_three_inner_generations_are_warned_about_with_the_budget_that_suffices():
    q = _problem()
    with pytest.warns(UserWarning) as caught:
        TwoStep(q.space, 0, budget=80, inner_options={"popsize": 40})  # the issue's --budget 80
    messages = [str(w.message) for w in caught]
    assert len(messages) == 3 and all("a budget of 360 gives every phase 3 generations" in m for m in messages)
    assert messages[0].startswith("two-step: phase 'pilot' gets 27 evaluations, 0.68 generations of the inner "
                                  "'pso' (popsize 40)")
    import warnings

    with warnings.catch_warnings():
        warnings.simplefilter("error")
        TwoStep(q.space, 0, budget=360, inner_options={"popsize": 40})  # the advised budget: silent
    with pytest.raises(ValueError) as info:
        TwoStep(q.space, 0, budget=3, inner_options={"popsize": 4})  # below the hard minimum: refused
    assert "budget 3 is too small: the pilot needs 3 evaluations and each step at least one" in str(info.value)
