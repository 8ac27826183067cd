"""Successive halving across fidelity levels (``mf-halving``): who is promoted, what it costs, that the history holds
the problem's own level only, and that a run is reproducible and resumable; on a cheap problem with levels, then on
the hexapod."""

import json
import math

import numpy as np
import pandas as pd
import pytest

import optimizers
from optimizers import TIMING_COLUMNS, QuadraticProblem
from optimizers.problem import Evaluation

LEVELS = ("low", "mid", "full")
#: physics steps of one evaluation at each level
STEPS = {"low": 10, "mid": 100, "full": 1000}


class LeveledQuadratic(QuadraticProblem):
    """The quadratic at three levels: a cheaper level adds a deterministic ripple (smaller at ``mid``); every
    evaluated point is logged per level, in ``log`` (shared by the levels)."""

    def __init__(self, level: str = "full", log=None):
        super().__init__(4, x0=np.ones(4))
        self.level, self.log = level, {name: [] for name in LEVELS} if log is None else log

    @property
    def fidelities(self):
        return LEVELS[: LEVELS.index(self.level) + 1]

    def at_fidelity(self, name):
        if name not in self.fidelities:
            return super().at_fidelity(name)
        return LeveledQuadratic(name, self.log)

    def evaluate(self, x):
        ev = super().evaluate(x)
        ripple = {"low": 0.05, "mid": 0.01, "full": 0.0}[self.level] * math.sin(40 * float(np.sum(x)))
        self.log[self.level].append(np.asarray(x, float).copy())
        return Evaluation(ev.fitness + ripple, {**ev.objectives, "physics_steps": float(STEPS[self.level])})

    def describe(self):
        return {**super().describe(), "level": self.level}


def run(problem, budget, seed=0, **kwargs):
    options = {"popsize": 9, "eta": 3, **kwargs.pop("options", {})}
    return optimizers.minimize(problem, budget, optimizer="mf-halving", options=options, seed=seed, progress=False,
                               **kwargs)


def test_each_level_promotes_its_best_third_and_the_history_holds_the_problem_s_own_level():
    problem = LeveledQuadratic()
    result = run(problem, 3)  # three generations, each 9 candidates at low, 3 at mid, 1 at full
    log = problem.log
    assert [len(log[n]) for n in LEVELS] == [3 * 9, 3 * 3, 3 * 1]
    for g in range(3):
        low, mid = log["low"][9 * g: 9 * g + 9], log["mid"][3 * g: 3 * g + 3]
        low_f = [problem.at_fidelity("low").evaluate(x).fitness for x in low]
        assert all(any(np.array_equal(m, low[i]) for m in mid) for i in np.argsort(low_f)[:3])
        mid_f = [problem.at_fidelity("mid").evaluate(x).fitness for x in mid]
        asked = result.history[list(problem.space.names)].to_numpy()[g]
        assert np.array_equal(asked, mid[int(np.argmin(mid_f))])
        assert result.history["fitness"].iloc[g] == problem.evaluate(asked).fitness  # the problem's own level
    report = result.extra["screening"]
    assert report["levels"] == {"low": {"evaluations": 27, "physics_steps": 270},
                                "mid": {"evaluations": 9, "physics_steps": 900}}
    assert report["physics_steps"] == 1170 and report["evaluations"] == 36
    assert (result.history["physics_steps"] == STEPS["full"]).all()


def test_levels_option_skips_a_level_and_bad_levels_are_one_line_errors():
    problem = LeveledQuadratic()
    result = run(problem, 2, options={"levels": "mid"})
    assert list(result.extra["screening"]["levels"]) == ["mid"] and not problem.log["low"]
    for bad in ("nope", "mid,low", "mid,mid"):
        with pytest.raises(ValueError, match="option 'levels' must name distinct levels") as exc:
            run(LeveledQuadratic(), 2, options={"levels": bad})
        assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="no cheaper fidelity level"):
        run(QuadraticProblem(3), 2)
    with pytest.raises(ValueError, match="no cheaper fidelity level"):
        run(LeveledQuadratic("low"), 2)


def test_the_same_seed_gives_the_same_run_and_an_interrupted_one_resumes_exactly(tmp_path):
    whole = run(LeveledQuadratic(), 6, seed=3)
    again = run(LeveledQuadratic(), 6, seed=3)
    other = run(LeveledQuadratic(), 6, seed=4)
    bare = lambda r: r.history.drop(columns=list(TIMING_COLUMNS))  # noqa: E731
    assert bare(whole).equals(bare(again)) and not bare(whole).equals(bare(other))
    store = tmp_path / "run.db"
    first = run(LeveledQuadratic(), 6, seed=3, store=store, callback=lambda info: info.generation == 2)
    assert first.n_evaluations == 3
    resumed = run(LeveledQuadratic(), 6, seed=3, store=store, resume=True)
    assert bare(resumed).equals(bare(whole))
    assert resumed.extra == whole.extra


def test_the_screening_runs_on_the_threads_asked_and_its_run_does_not_depend_on_them():
    calls = []

    class Counting(LeveledQuadratic):
        def at_fidelity(self, name):
            screen = super().at_fidelity(name)
            screen.evaluate_batch = lambda points, *, threads=1: calls.append(threads) or [  # noqa: E731
                screen.evaluate(x) for x in points]
            return screen

    bare = lambda r: r.history.drop(columns=list(TIMING_COLUMNS))  # noqa: E731
    two = run(Counting(), 4, seed=1, options={"threads": 2})
    assert calls and set(calls) == {2}
    one = run(LeveledQuadratic(), 4, seed=1)
    assert bare(two).equals(bare(one)) and two.extra == one.extra
    with pytest.raises(ValueError, match="threads"):
        run(LeveledQuadratic(), 4, options={"threads": 0})


def test_screening_pays_on_a_problem_whose_cheap_levels_rank_well():
    """At the same physics steps, screened CMA-ES ends at least as low as CMA-ES on the problem's own level."""
    spent = run(LeveledQuadratic(), 20, seed=0)
    steps = spent.history["physics_steps"].sum() + spent.extra["screening"]["physics_steps"]
    plain = optimizers.minimize(LeveledQuadratic(), int(steps // STEPS["full"]), optimizer="cmaes",
                                options={"popsize": 9}, seed=0, progress=False)
    assert spent.best_fitness <= plain.best_fitness


@pytest.mark.slow  # real simulations at two levels and the summary's two evaluations: ≈ 30 s on a loaded host
def test_on_the_hexapod_the_command_line_counts_the_screening_in_the_run_s_physics_steps(tmp_path):
    from hexapod_gym.app.cli import main
    from hexapod_gym.app.problem import HexapodProblem

    assert HexapodProblem(fidelity="medium").fidelities == ("low", "medium")
    run_dir = tmp_path / "run"
    assert main(["optimize", "--optimizer", "mf-halving", "--fidelity", "medium", "--budget", "1", "--population",
                 "3", "--executor", "serial", "--no-figures", "--quiet", "--out", str(run_dir)]) == 0
    summary = json.loads((run_dir / "summary.json").read_text())
    history = pd.read_csv(run_dir / "history.csv")
    screening = summary["optimizer_report"]["screening"]
    assert screening["levels"]["low"]["evaluations"] == 3 and len(history) == 1
    assert summary["physics_steps"] == history["physics_steps"].sum() + screening["physics_steps"]
    assert screening["physics_steps"] > 0
