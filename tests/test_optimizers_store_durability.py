"""The run store's main file is complete up to the last checkpointed generation; a lost or torn write-ahead
log is reported with what it lost, never replayed silently; one writer at a time; errors name the store."""

from __future__ import annotations

import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import textwrap
import warnings
from pathlib import Path

import numpy as np
import pytest

import optimizers
from optimizers import TIMING_COLUMNS, RunStore
from optimizers.integrity import digest as _digest
from optimizers.store import (
    StoreBusyError,
    StoreError,
    StoreExistsError,
    StoreRecoveryWarning,
    inspect_wal,
)

from helpers import SlowQuadratic, calls
from stop_points import child_code, wait_for_stop

TESTS = Path(__file__).resolve().parent
RUN = {"optimizer": "pso", "options": {"popsize": 6}, "seed": 3, "progress": False}
BUDGET = 23


def _problem(**kwargs):
    return SlowQuadratic(4, x0=np.ones(4), **kwargs)


def _reproducible(result):
    return result.history.drop(columns=list(TIMING_COLUMNS))


def _reference(budget=BUDGET, **run):
    return optimizers.minimize(_problem(), budget, **{**RUN, **run})


def test_the_main_file_alone_holds_every_checkpointed_generation_during_a_run(tmp_path):
    path, copies = tmp_path / "run.db", []

    def copy_main_file_only(info):
        copy = tmp_path / f"copy{info.generation}.db"
        shutil.copy(path, copy)
        copies.append((copy, info.n_evaluations))

    optimizers.minimize(_problem(), BUDGET, store=path, callback=copy_main_file_only, **RUN)
    for copy, told in copies:
        with warnings.catch_warnings(record=True) as caught:
            warnings.simplefilter("always")
            with RunStore.open(copy) as store:
                assert store.count() == told and store.latest_checkpoint().n_told == told
        if told < BUDGET:  # copied while the run was running, without the log: said, not hidden
            assert any(issubclass(w.category, StoreRecoveryWarning) and "may be lost" in str(w.message)
                       for w in caught)


def _killed_run(tmp_path, budget=60):
    """A run in a subprocess, SIGKILLed in the middle of generation 3 (evaluations 24…31, popsize 8): the child
    blocks once 28 are stored (stop_points.py) and is killed there."""
    path = tmp_path / "run.db"
    code = child_code(28, str(TESTS), textwrap.dedent(f"""
        import numpy as np, optimizers
        from helpers import SlowQuadratic
        optimizers.minimize(SlowQuadratic(4, x0=np.ones(4)), {budget}, optimizer="pso",
                            options={{"popsize": 8}}, seed=3, store={str(path)!r}, progress=False)
    """))
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    wait_for_stop(proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    return path


def _lost(caught) -> tuple[int, int]:
    messages = [str(w.message) for w in caught if issubclass(w.category, StoreRecoveryWarning)]
    assert len(messages) == 1, messages
    m = re.search(r"(\d+) of the (\d+) evaluations the run committed are lost", messages[0])
    assert m, messages[0]
    return int(m[1]), int(m[2])


def test_a_killed_run_loses_nothing_up_to_its_checkpoint_and_a_lost_or_torn_log_is_counted(tmp_path):
    path = _killed_run(tmp_path)
    wal = Path(str(path) + "-wal")
    assert wal.stat().st_size > 0 and Path(str(path) + "-lock").exists()
    reference = _reference(60, options={"popsize": 8})

    # 1. the main file alone (copied with its -lock file, without the log): the in-flight generation is lost,
    #    and counted; everything told is there, and the resumed run is the uninterrupted one
    alone = tmp_path / "alone"
    alone.mkdir()
    shutil.copy(path, alone / "run.db")
    shutil.copy(str(path) + "-lock", alone / "run.db-lock")
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        resumed = optimizers.resume(alone / "run.db", _problem(), progress=False)
    lost, committed = _lost(caught)
    assert committed == 28 and lost == 4  # the 24 told evaluations are in the main file
    assert _reproducible(resumed).equals(_reproducible(reference))
    with RunStore.open(alone / "run.db") as store:
        assert "lost" in store.meta["recoveries"][0]["report"]

    # 2. the log torn in the middle of a frame: SQLite drops its tail; reported with the number lost
    torn = tmp_path / "torn"
    torn.mkdir()
    for suffix in ("", "-wal", "-lock"):
        shutil.copy(str(path) + suffix, str(torn / "run.db") + suffix)
    torn_wal = Path(str(torn / "run.db") + "-wal")
    frame = 24 + int.from_bytes(torn_wal.read_bytes()[8:12], "big")  # frame header + page (WAL header word 3)
    with open(torn_wal, "r+b") as f:  # in the middle of a frame a third of the way in
        f.truncate(32 + (torn_wal.stat().st_size - 32) // frame // 3 * frame + frame // 2)
    assert inspect_wal(torn / "run.db").torn
    log = tmp_path / "calls.txt"
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        resumed = optimizers.resume(torn / "run.db", _problem(log_path=str(log)), progress=False)
    lost, committed = _lost(caught)
    assert lost >= 1 and committed == 28
    assert len(calls(log)) == 60 - (committed - lost)  # exactly the lost ones and the rest are evaluated
    assert _reproducible(resumed).equals(_reproducible(reference))


def test_inspect_wal_tells_an_intact_log_from_a_torn_one(tmp_path):
    path = tmp_path / "w.db"
    db = sqlite3.connect(path)
    db.execute("PRAGMA journal_mode=WAL")
    db.execute("PRAGMA wal_autocheckpoint=0")
    db.execute("CREATE TABLE t (v BLOB)")
    for _ in range(3):
        db.execute("INSERT INTO t VALUES (randomblob(100))")
        db.commit()
    wal = Path(str(path) + "-wal")
    data = wal.read_bytes()
    state = inspect_wal(path)
    assert state.exists and not state.torn and state.committed_frames >= 4 and state.discarded_bytes == 0
    db.close()
    wal.write_bytes(data[:-100])  # a partial last frame
    assert inspect_wal(path).torn and "partial frame" in inspect_wal(path).reason
    damaged = bytearray(data)
    damaged[-50] ^= 0xFF  # a flipped bit in the last page
    wal.write_bytes(bytes(damaged))
    assert inspect_wal(path).torn and "damaged" in inspect_wal(path).reason
    wal.unlink()
    assert not inspect_wal(path).exists


def test_export_writes_one_self_contained_file_that_resumes(tmp_path):
    path = tmp_path / "run.db"
    stopped = optimizers.minimize(_problem(), BUDGET, store=path, callback=lambda info: info.generation == 1, **RUN)
    assert stopped.stopped_early
    out = tmp_path / "elsewhere"
    out.mkdir()
    with RunStore.open(path) as store:
        store.export(out / "copy.db")
        with pytest.raises(FileExistsError, match="already exists"):
            store.export(out / "copy.db")
    assert sorted(p.name for p in out.iterdir()) == ["copy.db"]
    db = sqlite3.connect(out / "copy.db")
    assert db.execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    db.close()
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # nothing lost, nothing to report
        resumed = optimizers.resume(out / "copy.db", _problem(), progress=False)
    assert _reproducible(resumed).equals(_reproducible(_reference()))


def test_a_second_writer_is_refused_with_a_message_that_names_the_store(tmp_path):
    path, _ = tmp_path / "run.db", optimizers.minimize(_problem(), BUDGET, store=tmp_path / "run.db", **RUN)
    with RunStore.open(path, write=True):
        with pytest.raises(StoreBusyError, match=f"another process is writing run store {re.escape(str(path))}"):
            optimizers.minimize(_problem(), BUDGET, store=path, resume=True, **RUN)
        with RunStore.open(path) as reader:  # readers are never refused
            assert reader.count() == BUDGET
    with RunStore.open(path, write=True) as store:  # released with the first writer
        assert store.meta["status"] == "complete"


def test_an_existing_store_says_resume_and_names_the_path(tmp_path):
    path = tmp_path / "run.db"
    optimizers.minimize(_problem(), BUDGET, store=path, **RUN)
    with pytest.raises(StoreExistsError, match="pass resume=True") as info:
        optimizers.minimize(_problem(), BUDGET, store=path, **RUN)
    assert info.value.path == path  # for a CLI to say --resume instead


def test_a_damaged_checkpoint_is_one_line_naming_the_store_and_a_failed_resume_keeps_the_status(tmp_path):
    path = tmp_path / "run.db"
    optimizers.minimize(_problem(), BUDGET, store=path, callback=lambda info: info.generation == 1, **RUN)
    with pytest.raises(ValueError, match="executor must be"):  # fails before anything is evaluated
        optimizers.minimize(_problem(), BUDGET, store=path, resume=True, executor=object(), **RUN)
    with RunStore.open(path) as store:
        assert store.meta["status"] == "stopped"
    db = sqlite3.connect(path)
    db.execute("UPDATE checkpoints SET state = x'8004deadbeef'")
    db.commit()
    with pytest.raises(StoreError) as info:
        optimizers.resume(path, _problem(), progress=False)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "checkpoint of generation 1 does not match" in message
    row = db.execute("SELECT generation, n_told, state, created_at FROM checkpoints").fetchone()
    db.execute("UPDATE checkpoints SET digest = ?", (_digest(row),))  # the checksum fits, the pickle does not
    db.commit()
    db.close()
    with pytest.raises(StoreError) as info:
        optimizers.resume(path, _problem(), progress=False)
    message = str(info.value)
    assert "\n" not in message and str(path) in message and "checkpoint of generation 1 cannot be read" in message
    with RunStore.open(path) as store:
        assert store.meta["status"] == "stopped"


@pytest.mark.parametrize("damage, words", [
    ("DELETE FROM evaluations WHERE eval = 3", "only 11 of them are stored"),
    ("UPDATE evaluations SET fitness = fitness + 1 WHERE eval = 3", "the row of evaluation 3 .* does not match"),
])
def test_told_evaluations_that_are_missing_or_changed_refuse_the_resume(tmp_path, damage, words):
    path = tmp_path / "run.db"
    optimizers.minimize(_problem(), BUDGET, store=path, callback=lambda info: info.generation == 1, **RUN)
    db = sqlite3.connect(path)
    db.execute(damage)
    db.commit()
    db.close()
    with pytest.raises(StoreError, match=f"run store {re.escape(str(path))} is damaged: .*{words}"):
        optimizers.resume(path, _problem(), progress=False)


def test_a_store_in_a_missing_directory_names_the_path(tmp_path):
    path = tmp_path / "no-such-dir" / "run.db"
    with pytest.raises(FileNotFoundError, match=f"run store {re.escape(str(path))}: directory .* does not exist"):
        optimizers.minimize(_problem(), BUDGET, store=path, **RUN)


def test_a_read_only_store_names_the_file(tmp_path, monkeypatch):
    path = tmp_path / "run.db"
    optimizers.minimize(_problem(), BUDGET, store=path, callback=lambda info: info.generation == 1, **RUN)
    connect = RunStore._connect

    def read_only(cls, p):  # as a file on a read-only mount would be (the tests run as root)
        db, mode = connect.__func__(cls, p)
        db.execute("PRAGMA query_only=1")
        return db, mode

    monkeypatch.setattr(RunStore, "_connect", classmethod(read_only))
    with pytest.raises(StoreError, match=f"run store {re.escape(str(path))} is read-only"):
        optimizers.resume(path, _problem(), progress=False)


def test_an_empty_sqlite_file_is_not_called_a_foreign_file(tmp_path):
    path = tmp_path / "run.db"
    sqlite3.connect(path).execute("PRAGMA user_version=1").connection.close()  # a store copied without its log, as
    with pytest.raises(StoreError, match="holds no run-store tables.*without its write-ahead log run.db-wal"):
        RunStore.open(path)  # WAL-only stores were before the main file was checkpointed


def test_the_store_export_command_writes_a_self_contained_copy(tmp_path, capsys):
    from hexapod_gym.app.cli import main

    run = tmp_path / "run"
    run.mkdir()
    optimizers.minimize(_problem(), BUDGET, store=run / "store.sqlite", **RUN)
    assert main(["store-export", str(run), str(tmp_path / "copy.db")]) == 0
    assert f"exported the {BUDGET} evaluations of {run / 'store.sqlite'}" in capsys.readouterr().out
    with RunStore.open(tmp_path / "copy.db") as store:
        assert store.count() == BUDGET and store.meta["status"] == "complete"
    assert main(["store-export", str(run), str(tmp_path / "copy.db")]) == 2  # never overwrites
    assert "already exists" in capsys.readouterr().err
