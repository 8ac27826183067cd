"""The run store and resume: crash anywhere (SIGKILL, Ctrl-C, mid-generation, before a checkpoint) and the
resumed run ends exactly as an uninterrupted one, without losing or repeating a completed evaluation."""

from __future__ import annotations

import json
import os
import signal
import sqlite3
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

import optimizers
from optimizers import TIMING_COLUMNS, QuadraticProblem, RunStore
from optimizers.integrity import digest as _digest
from optimizers.store import StoreError

from helpers import CrashingProblem, SimulatedCrash, SlowQuadratic, calls
from stop_points import child_code, wait_for_stop

TESTS = Path(__file__).resolve().parent

#: The deterministic plugins, with small-run options (popsize 6 so that budget 23 ends in a partial batch).
DETERMINISTIC = {"pso": {"popsize": 6}, "cmaes": {"popsize": 6}, "ga": {"popsize": 6}, "random": {"popsize": 6},
                 "ng:DE": {"popsize": 6}, "ng:NGOpt": {"popsize": 6}}
BUDGET = 23


def _problem(**kwargs):
    return SlowQuadratic(4, x0=np.ones(4), **kwargs)


def _reproducible(result):
    return result.history.drop(columns=list(TIMING_COLUMNS))


def _reference(name, options, budget=BUDGET, seed=3):
    return optimizers.minimize(_problem(), budget, optimizer=name, options=options, seed=seed, progress=False)


def _assert_same_run(resumed, reference, store_path):
    assert _reproducible(resumed).equals(_reproducible(reference))
    assert (resumed.best_fitness, resumed.best_eval) == (reference.best_fitness, reference.best_eval)
    assert np.array_equal(resumed.best_x, reference.best_x)
    with RunStore.open(store_path) as store:
        evals = store.evaluations()
        assert sorted(evals) == list(range(reference.budget))
        assert store.meta["status"] == "complete"


@pytest.mark.parametrize("name", list(DETERMINISTIC))
def test_crash_mid_generation_then_resume_matches_an_uninterrupted_run(name, tmp_path):
    options, path, log = DETERMINISTIC[name], tmp_path / "run.db", tmp_path / "calls.txt"
    crash_at = 15  # in the third generation of six
    with pytest.raises(SimulatedCrash):
        optimizers.minimize(CrashingProblem(_problem(), crash_at), BUDGET, optimizer=name, options=options,
                            seed=3, store=path, progress=False)
    with RunStore.open(path) as store:
        assert store.count() == crash_at and store.meta["status"] == "failed"
        assert store.latest_checkpoint().generation == 1
    resumed = optimizers.resume(path, _problem(log_path=str(log)), progress=False)
    assert len(calls(log)) == BUDGET - crash_at  # nothing evaluated twice
    _assert_same_run(resumed, _reference(name, options), path)


TWO_STEP = {"top_k": 2, "inner_options": {"popsize": 6}}  # budget 23: pilot 8, step 1 8, step 2 7 evaluations


@pytest.mark.filterwarnings("ignore:two-step. phase:UserWarning")  # phases of 1–2 inner generations: on purpose
@pytest.mark.parametrize("crash_at", [8, 11, 16])
def test_two_step_resumes_across_its_phases_as_an_uninterrupted_run(crash_at, tmp_path):
    """The main job's default optimiser, crashed with all the pilot's evaluations stored but not told (8: the CR
    ranking and step 1's inner optimiser still to come), inside step 1 (11), and with step 1 complete but not told
    (16: step 2's inner optimiser still to be built from step 1's best): the resume ends as an uninterrupted run."""
    path, log = tmp_path / "run.db", tmp_path / "calls.txt"
    with pytest.raises(SimulatedCrash):
        optimizers.minimize(CrashingProblem(_problem(), crash_at), BUDGET, optimizer="two-step", options=TWO_STEP,
                            seed=3, store=path, progress=False)
    resumed = optimizers.resume(path, _problem(log_path=str(log)), progress=False)
    assert len(calls(log)) == BUDGET - crash_at
    _assert_same_run(resumed, _reference("two-step", TWO_STEP), path)
    assert resumed.extra["phase_evaluations"] == {"pilot": [0, 8], "step1": [8, 16], "step2": [16, 23]}
    assert resumed.extra == _reference("two-step", TWO_STEP).extra  # the same CR table, groups and phase bests


@pytest.mark.parametrize("name", ["pso", "ga"])
def test_crash_between_the_last_evaluation_and_the_checkpoint(name, tmp_path, monkeypatch):
    options, path, log = DETERMINISTIC[name], tmp_path / "run.db", tmp_path / "calls.txt"
    write_checkpoint = RunStore.write_checkpoint

    def crash_at_generation_2(self, generation, n_told, state):
        if generation == 2:
            raise SimulatedCrash("killed before the checkpoint")
        write_checkpoint(self, generation, n_told, state)

    monkeypatch.setattr(RunStore, "write_checkpoint", crash_at_generation_2)
    with pytest.raises(SimulatedCrash):
        optimizers.minimize(_problem(), BUDGET, optimizer=name, options=options, seed=3, store=path, progress=False)
    monkeypatch.setattr(RunStore, "write_checkpoint", write_checkpoint)
    with RunStore.open(path) as store:
        assert store.count() == 18 and store.latest_checkpoint().generation == 1
    resumed = optimizers.resume(path, _problem(log_path=str(log)), progress=False)
    assert len(calls(log)) == BUDGET - 18
    _assert_same_run(resumed, _reference(name, options), path)


def _run_in_subprocess(path, name, options, budget, stop_after):
    """The run in a child process that blocks once ``stop_after`` evaluations are stored (stop_points.py)."""
    # Ctrl-C as a user sends it, even when this suite runs in the background (which starts it ignored)
    code = child_code(stop_after, str(TESTS),
                      "import signal; signal.signal(signal.SIGINT, signal.default_int_handler)\n"
                      "import numpy as np, optimizers\n"
                      "from helpers import SlowQuadratic\n"
                      f"optimizers.minimize(SlowQuadratic(4, x0=np.ones(4)), {budget}, optimizer={name!r}, "
                      f"options={options!r}, seed=3, store={str(path)!r}, progress=False)\n")
    return subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _interrupt_at_stop(proc, sig):
    wait_for_stop(proc)
    proc.send_signal(sig)
    return proc.communicate(timeout=60)


@pytest.mark.parametrize("name", ["pso", "cmaes"])
def test_sigkill_mid_run_then_resume(name, tmp_path):
    """SIGKILL in the middle of generation 4 (27 of 60 stored, popsize 8): the store is intact, and the resume
    evaluates exactly the 33 missing and ends as an uninterrupted run."""
    options, path, log, budget = {"popsize": 8}, tmp_path / "run.db", tmp_path / "calls.txt", 60
    proc = _run_in_subprocess(path, name, options, budget, stop_after=27)
    _interrupt_at_stop(proc, signal.SIGKILL)
    assert proc.returncode == -signal.SIGKILL
    with RunStore.open(path) as store:
        done = store.count()
        assert store.meta["status"] == "running"
    assert done == 27
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA integrity_check").fetchone()[0] == "ok"
    db.close()
    resumed = optimizers.resume(path, _problem(log_path=str(log)), progress=False)
    assert len(calls(log)) == budget - done
    _assert_same_run(resumed, _reference(name, options, budget), path)


def test_ctrl_c_closes_the_store_cleanly_and_the_run_resumes(tmp_path):
    """Ctrl-C (SIGINT) after 20 stored evaluations: the store is closed (log folded, status interrupted) and the
    resume ends as an uninterrupted run."""
    path, log, budget = tmp_path / "run.db", tmp_path / "calls.txt", 60
    proc = _run_in_subprocess(path, "pso", {"popsize": 8}, budget, stop_after=20)
    _, stderr = _interrupt_at_stop(proc, signal.SIGINT)
    assert proc.returncode != 0 and "KeyboardInterrupt" in stderr
    assert not Path(str(path) + "-wal").exists() or Path(str(path) + "-wal").stat().st_size == 0
    with RunStore.open(path) as store:
        assert store.meta["status"] == "interrupted"
        done = store.count()
    assert done == 20
    resumed = optimizers.resume(path, _problem(log_path=str(log)), progress=False)
    assert len(calls(log)) == budget - done
    _assert_same_run(resumed, _reference("pso", {"popsize": 8}, budget), path)


def _stored_run(tmp_path, **kwargs):
    path = tmp_path / "run.db"
    args = {"optimizer": "pso", "options": {"popsize": 6}, "seed": 3, **kwargs}
    result = optimizers.minimize(_problem(), BUDGET, store=path, progress=False, **args)
    return path, result


@pytest.mark.parametrize("change, word", [
    ({"seed": 4}, "seed"), ({"optimizer": "ga"}, "optimizer"), ({"options": {"popsize": 7}}, "options"),
    ({"budget": BUDGET + 1}, "budget"), ({"problem": QuadraticProblem(4, offset=2.0)}, "problem"),
])
def test_resume_refuses_a_store_of_another_run(tmp_path, change, word):
    path, _ = _stored_run(tmp_path)
    args = {"optimizer": "pso", "options": {"popsize": 6}, "seed": 3, "budget": BUDGET, "problem": _problem(),
            **change}
    problem, budget = args.pop("problem"), args.pop("budget")
    with pytest.raises(ValueError, match=f"cannot resume .*different {word}"):
        optimizers.minimize(problem, budget, store=path, resume=True, progress=False, **args)


def test_an_existing_store_is_never_overwritten(tmp_path):
    path, _ = _stored_run(tmp_path)
    with pytest.raises(FileExistsError, match="resume=True"):
        _stored_run(tmp_path)


def test_resuming_a_complete_run_evaluates_nothing(tmp_path):
    path, result = _stored_run(tmp_path)
    log = tmp_path / "calls.txt"
    again = optimizers.minimize(_problem(log_path=str(log)), BUDGET, optimizer="pso", options={"popsize": 6},
                                seed=3, store=path, resume=True, progress=False)
    assert calls(log) == [] and _reproducible(again).equals(_reproducible(result))
    assert again.history[list(TIMING_COLUMNS)].equals(result.history[list(TIMING_COLUMNS)])


def test_resume_detects_a_store_that_does_not_match_the_asks(tmp_path):
    path = tmp_path / "run.db"
    with pytest.raises(SimulatedCrash):
        optimizers.minimize(CrashingProblem(_problem(), 15), BUDGET, optimizer="pso", options={"popsize": 6},
                            seed=3, store=path, progress=False)
    db = sqlite3.connect(path)
    db.execute("UPDATE evaluations SET x = '[0.5, 0.5, 0.5, 0.5]' WHERE eval = 13")  # in the generation in flight
    db.commit()
    with pytest.raises(StoreError, match="the row of evaluation 13 .* does not match its checksum"):
        optimizers.resume(path, _problem(), progress=False)  # edited without its checksum: damage
    # the same row with a checksum that fits: what a plugin that asks differently after a restart leaves
    row = db.execute("SELECT * FROM evaluations WHERE eval = 13").fetchone()
    db.execute("UPDATE evaluations SET digest = ? WHERE eval = 13", (_digest(row[:-1]),))
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="evaluation 13 in the store is not what pso asks now"):
        optimizers.resume(path, _problem(), progress=False)


def test_store_contents(tmp_path):
    path, result = _stored_run(tmp_path)
    db = sqlite3.connect(path)
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "wal"
    meta = {k: json.loads(v) for k, v in db.execute("SELECT key, value FROM meta")}
    assert meta["problem"] == _problem().describe() and meta["optimizer"] == "pso" and meta["seed"] == 3
    assert meta["budget"] == BUDGET and meta["options"]["popsize"] == 6 and meta["status"] == "complete"
    assert {"python", "numpy", "hexapod-gym"} <= set(meta["versions"])
    rows = db.execute("SELECT eval, generation, x, parameters, objectives, fitness, flags FROM evaluations "
                      "ORDER BY eval").fetchall()
    db.close()
    assert [r[0] for r in rows] == list(range(BUDGET)) and rows[-1][1] == 3
    for (i, _generation, x, _params, objectives, fitness, flags) in rows:
        assert np.array_equal(json.loads(x), result.history.loc[i, ["x0", "x1", "x2", "x3"]].to_numpy(float))
        assert json.loads(objectives) == {"quadratic_part": result.history.loc[i, "quadratic_part"]}
        assert fitness == result.history.loc[i, "fitness"] and json.loads(flags) == []
    assert result.store_path == path
    assert not any(p.name.endswith(("-wal", "-shm")) for p in tmp_path.iterdir())
    os.remove(path)


def test_ctrl_c_during_a_write_is_held_until_the_write_is_committed(tmp_path, monkeypatch):
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)  # as in a terminal, even in the background
    try:
        _ctrl_c_during_a_write(tmp_path, monkeypatch)
    finally:
        signal.signal(signal.SIGINT, previous)


def _ctrl_c_during_a_write(tmp_path, monkeypatch):
    store = RunStore.create(tmp_path / "run.db", {"budget": 1})
    execute = store._db.execute

    def execute_with_ctrl_c(sql, *args):
        if sql.startswith("INSERT INTO evaluations"):
            signal.raise_signal(signal.SIGINT)  # Ctrl-C in the middle of the transaction
        return execute(sql, *args)

    monkeypatch.setattr(store, "_db", type("Db", (), {"execute": staticmethod(execute_with_ctrl_c)})())
    record = optimizers.store.StoredEvaluation(0, 0, np.zeros(2), {"a": 0.0, "b": 0.0}, {}, 1.0, (), None, 1, 0.0,
                                               0.0, 0.0)
    with pytest.raises(KeyboardInterrupt):
        store.write_evaluation(record)
    monkeypatch.undo()
    assert store.count() == 1  # committed before the KeyboardInterrupt was raised
    store.close()


def test_resuming_with_other_library_versions_warns_and_names_them(tmp_path, monkeypatch):
    import warnings

    mz = sys.modules["optimizers.minimize"]  # the module (the package's ``minimize`` is the function)
    path, _ = _stored_run(tmp_path)
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # the same versions: no warning
        optimizers.minimize(_problem(), BUDGET, optimizer="pso", options={"popsize": 6}, seed=3, store=path,
                            resume=True, progress=False)
    recorded = mz.versions

    def newer(distributions):
        return {k: ("99.0" if k == "numpy" else v) for k, v in recorded(distributions).items()}

    monkeypatch.setattr(mz, "versions", newer)
    with pytest.warns(RuntimeWarning, match=r"other versions than it was recorded with \(numpy .* → 99\.0\)"):
        optimizers.minimize(_problem(), BUDGET, optimizer="pso", options={"popsize": 6}, seed=3, store=path,
                            resume=True, progress=False)
