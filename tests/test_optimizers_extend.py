"""Extending a finished run to a larger budget (``minimize(..., resume=True, extend=True)``): the stored history
unchanged and the continuation that of a run started with the larger budget, for the plugins whose asks do not
depend on the budget; the others refused with the reason, and so is a run whose budget ended inside a
generation."""

from __future__ import annotations

import sqlite3
import warnings

import pytest

import optimizers
from optimizers import QuadraticProblem
from optimizers.minimize import TIMING_COLUMNS
from optimizers.multiobjective import DTLZ2Problem
from optimizers.store import RunStore

POP = 4
EXTENDABLE = [("pso", {"popsize": POP}), ("cmaes", {"popsize": POP}), ("random", {"popsize": POP}),
              ("ga", {"popsize": POP}), ("optuna:TPESampler", {"popsize": POP}), ("nsga2", {"popsize": POP}),
              ("mo-random", {"popsize": POP})]


def _problem(name):
    return DTLZ2Problem(dim=4, n_objectives=2) if name in ("nsga2", "mo-random") else QuadraticProblem(3)


def _run(name, options, budget, store, **kwargs):
    return optimizers.minimize(_problem(name), budget, optimizer=name, options=options, seed=5, store=store,
                               progress=False, **kwargs)


def _rows(store) -> list[tuple]:
    """The stored evaluations but their timings, exactly (the x and objectives JSON text, fitness bits)."""
    with sqlite3.connect(f"file:{store}?mode=ro", uri=True) as db:
        return db.execute("SELECT eval, generation, x, parameters, objectives, fitness, flags FROM evaluations "
                          "ORDER BY eval").fetchall()


@pytest.mark.parametrize("name, options", EXTENDABLE, ids=[n for n, _ in EXTENDABLE])
def test_an_extended_run_equals_the_longer_run_and_keeps_its_history(tmp_path, name, options):
    if name.startswith("optuna"):
        pytest.importorskip("optuna")
    if name in ("ga", "nsga2"):
        pytest.importorskip("pymoo")
    short = _run(name, options, 2 * POP, tmp_path / "a.sqlite")
    before = _rows(tmp_path / "a.sqlite")
    extended = _run(name, options, 4 * POP, tmp_path / "a.sqlite", resume=True, extend=True)
    longer = _run(name, options, 4 * POP, tmp_path / "b.sqlite")
    assert _rows(tmp_path / "a.sqlite")[: 2 * POP] == before  # the history so far unchanged, bit for bit
    assert _rows(tmp_path / "a.sqlite") == _rows(tmp_path / "b.sqlite")
    drop = list(TIMING_COLUMNS)
    assert extended.history.drop(columns=drop).equals(longer.history.drop(columns=drop))
    assert short.n_evaluations == 2 * POP and extended.n_evaluations == 4 * POP and extended.budget == 4 * POP
    with RunStore.open(tmp_path / "a.sqlite") as store:
        assert store.meta["budget"] == 4 * POP and store.meta["status"] == "complete"


def test_an_extended_store_resumes_and_extends_again(tmp_path):
    store = tmp_path / "a.sqlite"
    _run("pso", {"popsize": POP}, POP, store)
    _run("pso", {"popsize": POP}, 2 * POP, store, resume=True, extend=True)
    RunStore.open(store, write=True).close()  # its told digest verifies
    _run("pso", {"popsize": POP}, 3 * POP, store, resume=True, extend=True)
    _run("pso", {"popsize": POP}, 3 * POP, tmp_path / "b.sqlite")
    assert _rows(store) == _rows(tmp_path / "b.sqlite")


@pytest.mark.parametrize("name, options, reason", [
    ("two-step", {"top_k": 1, "inner_options": {"popsize": POP}}, "splits the budget between its pilot"),
    ("ng:DE", {"popsize": POP}, "nevergrad builds its optimiser for the budget"),
])
def test_a_plugin_whose_schedule_depends_on_the_budget_is_refused_with_the_reason(tmp_path, name, options, reason):
    store = tmp_path / "a.sqlite"
    budget = 60 if name == "two-step" else 2 * POP
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # two-step's note on a small budget
        _run(name, options, budget, store)
        rows = _rows(store)
        with pytest.raises(ValueError, match=reason):
            _run(name, options, 2 * budget, store, resume=True, extend=True)
    assert _rows(store) == rows
    with RunStore.open(store) as s:
        assert s.meta["budget"] == budget


def test_a_run_whose_budget_ended_inside_a_generation_is_refused(tmp_path):
    store = tmp_path / "a.sqlite"
    _run("pso", {"popsize": POP}, POP + 2, store)
    rows = _rows(store)
    with pytest.raises(ValueError, match="budget ended inside generation 1 .2 of its 4 points"):
        _run("pso", {"popsize": POP}, 3 * POP, store, resume=True, extend=True)
    assert _rows(store) == rows
    with RunStore.open(store) as s:
        assert s.meta["budget"] == POP + 2 and s.meta["status"] == "complete"


def test_a_smaller_budget_or_no_extend_is_refused(tmp_path):
    store = tmp_path / "a.sqlite"
    _run("pso", {"popsize": POP}, 2 * POP, store)
    with pytest.raises(ValueError, match="an extension needs a larger budget"):
        _run("pso", {"popsize": POP}, POP, store, resume=True, extend=True)
    with pytest.raises(ValueError, match="different budget"):
        _run("pso", {"popsize": POP}, 4 * POP, store, resume=True)
    with pytest.raises(ValueError, match="extend=True extends a stored run"):
        _run("pso", {"popsize": POP}, 4 * POP, None, extend=True)

