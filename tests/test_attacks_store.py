"""Attacks on the run store: damage is detected, and a refused command writes nothing.

A store proves its own integrity (a checksum on every evaluation row and on the checkpoint, a chain over the
told generations): a bit flipped anywhere in a finished store's evaluation rows stops the resume with one line
naming the first bad row, ``store-check`` lists every problem, ``store-export`` refuses to copy damage.  Every
refusal (a resume of another run, a second writer, a damaged store, a second start in the same directory)
leaves ``config.json`` and the store byte for byte as they were.
"""

from __future__ import annotations

import hashlib
import json
import shutil
import sqlite3
import struct
from pathlib import Path

import pytest
from hypothesis import HealthCheck, given, settings, strategies as st

import optimizers
from optimizers import QuadraticProblem, RunStore
from optimizers.store import StoreError

RUN = {"optimizer": "random", "options": {"popsize": 4}, "seed": 5, "progress": False}
BUDGET = 12


def _problem():
    return QuadraticProblem(3)


def _finished_store(directory: Path) -> Path:
    path = directory / "run.db"
    optimizers.minimize(_problem(), BUDGET, store=path, **RUN)
    return path


def _files(path: Path) -> dict[str, str]:
    """SHA-256 of the store's files (main file, log, lock) that exist."""
    return {p.name: hashlib.sha256(p.read_bytes()).hexdigest()
            for p in (Path(f"{path}{s}") for s in ("", "-wal", "-lock")) if p.exists()}


def _row_positions(path: Path) -> list[int]:
    """Byte offsets, in the main file, of the evaluation rows' content: each row's text columns (x, parameters,
    objectives, its checksum) and its REAL columns (8 bytes, big-endian) wherever their bytes occur exactly once
    in the file (so the offset is the row's, not a stale copy's)."""
    data = path.read_bytes()
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    rows = db.execute("SELECT x, parameters, objectives, digest, fitness, eval_time_s, wall_time_s, completed_at "
                      "FROM evaluations").fetchall()
    db.close()
    positions = []
    for row in rows:
        for value in row:
            needle = value.encode() if isinstance(value, str) else struct.pack(">d", value)
            if len(needle) >= 8 and data.count(needle) == 1:
                start = data.index(needle)
                positions.extend(range(start, start + len(needle)))
    return positions


@pytest.fixture(scope="module")
def finished(tmp_path_factory):
    path = _finished_store(tmp_path_factory.mktemp("finished"))
    assert not Path(f"{path}-wal").exists()  # closed: every row is in the main file
    return path


def test_the_row_positions_cover_every_evaluation(finished):
    assert len(_row_positions(finished)) > BUDGET * 64  # x, parameters and a 64-character checksum per row


@settings(max_examples=60, deadline=None, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(data=st.data())
def test_a_bit_flipped_anywhere_in_the_evaluation_rows_stops_the_resume(finished, tmp_path_factory, data):
    positions = _row_positions(finished)
    offset = data.draw(st.sampled_from(positions), label="offset")
    bit = data.draw(st.integers(0, 7), label="bit")
    copy = tmp_path_factory.mktemp("flip") / "run.db"
    raw = bytearray(finished.read_bytes())
    raw[offset] ^= 1 << bit
    copy.write_bytes(bytes(raw))
    before = _files(copy)
    with pytest.raises(StoreError) as info:
        optimizers.minimize(_problem(), BUDGET, store=copy, resume=True, **RUN)
    message = str(info.value)
    assert "\n" not in message and str(copy) in message and "damaged" in message
    assert _files(copy) == before  # refused before anything was written


def test_the_first_damaged_row_is_named_and_store_check_lists_every_problem(tmp_path, capsys):
    from hexapod_gym.app.cli import main

    path = _finished_store(tmp_path)
    assert main(["store-check", str(path)]) == 0
    assert "healthy (12 evaluations" in capsys.readouterr().out
    db = sqlite3.connect(path)
    # an edited objective or parameter (outside what the optimiser was told) is damage like any other
    db.execute("UPDATE evaluations SET objectives = replace(objectives, '.', ',') WHERE eval = 6")
    db.execute("UPDATE evaluations SET parameters = replace(parameters, 'x1', 'x}') WHERE eval = 9")
    db.commit()
    db.close()
    before = _files(path)
    assert main(["store-check", str(path)]) == 2
    out = capsys.readouterr().out.splitlines()
    assert out[0].endswith("the row of evaluation 6 (generation 1) does not match its checksum (the first damaged row)")
    assert any("evaluation 9 (generation 2)" in line for line in out)
    with pytest.raises(StoreError, match="is damaged: the row of evaluation 6 .* first damaged row"):
        optimizers.minimize(_problem(), BUDGET, store=path, resume=True, **RUN)
    assert main(["store-export", str(path), str(tmp_path / "copy.db")]) == 2
    err = capsys.readouterr().err
    assert "it is damaged: the row of evaluation 6" in err and err.count("\n") == 1
    assert not (tmp_path / "copy.db").exists() and _files(path) == before


@pytest.mark.parametrize("damage, words", [
    ("DELETE FROM checkpoints", "its checkpoint of generation 2 is missing"),
    ("DROP TABLE checkpoints", "its table(s) checkpoints are missing"),
    ("UPDATE checkpoints SET n_told = 8", "its checkpoint of generation 2 does not match its checksum"),
    ("UPDATE meta SET value = replace(value, '\"n_told\":12', '\"n_told\":8') WHERE key = 'told'",
     "the digest of the evaluations told up to generation 2 is missing or names another generation"),
])
def test_a_damaged_checkpoint_or_chain_is_one_line(tmp_path, damage, words, capsys):
    from hexapod_gym.app.cli import main

    path = _finished_store(tmp_path)
    db = sqlite3.connect(path)
    db.execute(damage)
    db.commit()
    db.close()
    before = _files(path)
    with pytest.raises(StoreError) as info:
        optimizers.resume(path, _problem(), progress=False)
    assert words in str(info.value) and "\n" not in str(info.value)
    assert main(["store-check", str(path)]) == 2
    captured = capsys.readouterr()
    assert words in captured.out + captured.err
    assert _files(path) == before


def test_a_store_without_checksums_is_refused_not_trusted(tmp_path, capsys):
    from hexapod_gym.app.cli import main

    path = _finished_store(tmp_path)
    db = sqlite3.connect(path)
    db.execute("ALTER TABLE evaluations DROP COLUMN digest")  # as the stores written before checksums
    db.commit()
    db.close()
    with pytest.raises(StoreError, match="carries no checksums .* its integrity cannot be proved"):
        optimizers.resume(path, _problem(), progress=False)
    assert main(["store-check", str(path)]) == 2
    assert "carries no checksums" in capsys.readouterr().out


# ---------------------------------------------------------------------------------------------- refusals
def test_a_refused_resume_of_another_run_writes_nothing(tmp_path):
    path = tmp_path / "run.db"
    optimizers.minimize(_problem(), BUDGET, store=path, callback=lambda info: info.generation == 0, **RUN)
    wal = Path(f"{path}-wal")
    shutil.copy(path, tmp_path / "pristine.db")
    with RunStore.open(path, write=True) as store:  # leave a log next to the main file, as a killed run does
        store.set_meta("note", "x")
        store._db.execute("PRAGMA wal_checkpoint(PASSIVE)")
        shutil.copy(path, tmp_path / "killed.db")
        shutil.copy(wal, tmp_path / "killed.db-wal")
    killed = tmp_path / "killed.db"
    before = _files(killed)
    assert Path(f"{killed}-wal").stat().st_size > 0
    with pytest.raises(ValueError, match="written for a different seed"):
        optimizers.minimize(_problem(), BUDGET, store=killed, resume=True, **{**RUN, "seed": 6})
    assert _files(killed) == before  # the log was neither folded in nor removed


def test_a_second_resume_while_one_runs_leaves_config_and_store_unchanged(tmp_path, capsys):
    from hexapod_gym.app.cli import main

    run = tmp_path / "run"
    assert main(["optimize", "--optimizer", "random", "--budget", "2", "--population", "2", "--scenario", "flat",
                 "--cycles", "1", "--executor", "serial", "--no-figures", "--quiet", "--out", str(run)]) == 0
    config = (run / "config.json").read_bytes()
    store = run / "store.sqlite"
    with RunStore.open(store, write=True):  # the first resume, running
        before = _files(store)
        assert main(["optimize", "--resume", str(run), "--executor", "processes", "--workers", "2",
                     "--quiet", "--no-figures"]) == 2
        assert "another process is writing run store" in capsys.readouterr().err
        assert (run / "config.json").read_bytes() == config and _files(store) == before
    # the change is recorded once a resume goes on
    assert main(["optimize", "--resume", str(run), "--executor", "processes", "--workers", "2", "--quiet",
                 "--no-figures"]) == 0
    assert json.loads((run / "config.json").read_text())["executor"] == "processes"


def test_store_export_reads_its_source_without_changing_it(tmp_path, capsys):
    from hexapod_gym.app.cli import main

    path = _finished_store(tmp_path)
    rollback = tmp_path / "rollback.db"
    assert main(["store-export", str(path), str(rollback)]) == 0
    before = sorted(p.name for p in tmp_path.iterdir())
    digest = _files(rollback)
    assert main(["store-export", str(rollback), str(tmp_path / "again.db")]) == 0
    assert _files(rollback) == digest  # not switched to WAL, no -lock file
    assert sqlite3.connect(rollback).execute("PRAGMA journal_mode").fetchone()[0] == "delete"
    empty, junk = tmp_path / "empty.db", tmp_path / "junk"
    empty.write_bytes(b"")
    junk.write_text("not a store")
    for source in (empty, junk):
        assert main(["store-export", str(source), str(tmp_path / "x.db")]) == 2
        assert main(["store-check", str(source)]) == 2
    capsys.readouterr()
    assert empty.stat().st_size == 0 and junk.read_text() == "not a store"
    assert sorted(p.name for p in tmp_path.iterdir()) == sorted([*before, "again.db", "empty.db", "junk"])


def test_a_second_start_in_the_same_directory_deletes_nothing_of_the_first(tmp_path, capsys, monkeypatch):
    """Two starts with the same --out: the one that loses the race (here: the first start's config.json is
    written, its store not yet) is refused and removes nothing; the winner then runs and can be resumed."""
    import hexapod_gym.app.runs as runs
    from hexapod_gym.app.cli import main

    run = tmp_path / "run"
    argv = ["optimize", "--optimizer", "random", "--budget", "2", "--population", "2", "--scenario", "flat",
            "--cycles", "1", "--executor", "serial", "--no-figures", "--quiet", "--out", str(run)]
    minimize, second = runs.minimize, []

    def winner_then_loser(*args, **kwargs):
        if not second:  # while the winner is about to create its store, the loser starts
            second.append(main(argv))
        return minimize(*args, **kwargs)

    monkeypatch.setattr(runs, "minimize", winner_then_loser)
    assert main(argv) == 0
    assert second == [2]
    assert "already holds a run's config.json" in capsys.readouterr().err
    assert (run / "store.sqlite").exists() and (run / "summary.json").exists()
    monkeypatch.setattr(runs, "minimize", minimize)
    assert main(["optimize", "--resume", str(run), "--quiet", "--no-figures"]) == 0


def test_a_failed_start_removes_its_store_lock_and_config(tmp_path, capsys, monkeypatch):
    import hexapod_gym.app.runs as runs
    from hexapod_gym.app.cli import main

    minimize = runs.minimize  # the store is created, then the backend refuses: a start that fails after its store
    monkeypatch.setattr(runs, "minimize", lambda *a, **k: minimize(*a, **{**k, "executor": object()}))
    run = tmp_path / "run"
    assert main(["optimize", "--optimizer", "random", "--budget", "2", "--population", "2", "--scenario", "flat",
                 "--cycles", "1", "--executor", "serial", "--no-figures", "--quiet", "--out", str(run)]) == 2
    assert "executor must be" in capsys.readouterr().err
    assert not run.exists()  # store.sqlite, its -lock, config.json and the directory: all gone


def test_a_refused_resume_of_an_edited_config_leaves_config_store_and_log_unchanged(tmp_path, capsys):
    from hexapod_gym.app.cli import main

    run = tmp_path / "run"
    assert main(["optimize", "--optimizer", "random", "--budget", "2", "--population", "2", "--scenario", "flat",
                 "--cycles", "1", "--executor", "serial", "--no-figures", "--quiet", "--out", str(run)]) == 0
    store = run / "store.sqlite"
    saved = tmp_path / "saved"
    saved.mkdir()
    with RunStore.open(store, write=True) as writer:  # a log with a commit in it, as a killed run leaves
        writer.set_meta("status", "running")
        for suffix in ("", "-wal", "-lock"):
            shutil.copy(f"{store}{suffix}", saved / f"store.sqlite{suffix}")
    for suffix in ("", "-wal", "-lock"):
        shutil.copy(saved / f"store.sqlite{suffix}", f"{store}{suffix}")
    config = json.loads((run / "config.json").read_text())
    (run / "config.json").write_text(json.dumps({**config, "seed": 7}, indent=2))  # edited by hand
    before = {**_files(store), "config.json": hashlib.sha256((run / "config.json").read_bytes()).hexdigest()}
    assert Path(f"{store}-wal").stat().st_size > 0
    assert main(["optimize", "--resume", str(run), "--executor", "serial", "--quiet", "--no-figures"]) == 2
    assert "written for a different seed" in capsys.readouterr().err
    after = {**_files(store), "config.json": hashlib.sha256((run / "config.json").read_bytes()).hexdigest()}
    assert after == before  # the log neither folded into the main file nor removed (-shm, its index, aside)
