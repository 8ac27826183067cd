"""The run store: one SQLite file (standard library, WAL journal) per optimisation run.

Tables:

``meta``         ``key → JSON value``: ``problem`` (``problem.describe()``), ``optimizer``, ``options``, ``seed``,
                 ``budget``, ``versions``, ``created_at`` (Unix s) and ``status`` (``running``/``complete``/
                 ``stopped``/``interrupted``).
``evaluations``  one row per completed evaluation, committed in its own transaction as it completes:
                 ``eval`` (index in ask order), ``generation``, ``x`` (the optimised vector, JSON, exact
                 floats), ``parameters`` and ``objectives`` (JSON objects), ``fitness``, ``flags`` (JSON
                 list), ``error`` (traceback text or NULL), ``attempts``, ``eval_time_s``, ``wall_time_s``
                 (run time when it completed, summed over sessions), ``completed_at`` (Unix s).
``checkpoints``  the optimiser's ``state_dict()`` (cloudpickle) after the ``tell`` of ``generation``,
                 with ``n_told`` evaluations told so far; only the latest is kept.

WAL with ``synchronous=NORMAL``: a committed evaluation survives the death of the process (SIGKILL); a power
failure can lose the last commits but never corrupts the file.  Writes are made with SIGINT deferred, so
Ctrl-C never interrupts a transaction half-way.  One run writes to a store at a time (a second one fails on
its first duplicate evaluation index, leaving the file intact).
"""

from __future__ import annotations

import json
import math
import pickle
import signal
import sqlite3
import threading
import time
from collections.abc import Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np

__all__ = ["RunStore", "EvaluationRecord", "Checkpoint"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    eval INTEGER PRIMARY KEY, generation INTEGER NOT NULL, x TEXT NOT NULL, parameters TEXT NOT NULL,
    objectives TEXT NOT NULL, fitness REAL NOT NULL, flags TEXT NOT NULL, error TEXT, attempts INTEGER NOT NULL,
    eval_time_s REAL NOT NULL, wall_time_s REAL NOT NULL, completed_at REAL NOT NULL);
CREATE TABLE IF NOT EXISTS checkpoints (
    generation INTEGER PRIMARY KEY, n_told INTEGER NOT NULL, state BLOB NOT NULL, created_at REAL NOT NULL);
"""


@dataclass
class EvaluationRecord:
    """One row of the history (see the module docstring for the fields and units)."""

    eval: int
    generation: int
    x: np.ndarray
    parameters: dict[str, float]
    objectives: dict[str, float]
    fitness: float
    flags: tuple[str, ...]
    error: str | None
    attempts: int
    eval_time_s: float
    wall_time_s: float
    completed_at: float


@dataclass(frozen=True)
class Checkpoint:
    generation: int
    n_told: int
    state: dict


def _json(value) -> str:
    return json.dumps(value, allow_nan=True, separators=(",", ":"))


def normalise(value):
    """``value`` as it reads back from the store's JSON (tuples become lists, NumPy scalars floats)."""
    return json.loads(json.dumps(value, default=lambda o: o.tolist() if hasattr(o, "tolist") else str(o)))


@contextmanager
def _sigint_deferred():
    """Hold a Ctrl-C that arrives during a write until the write is over (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = signal.signal(signal.SIGINT, lambda *args: caught.append(args))
    try:
        yield
    finally:
        signal.signal(signal.SIGINT, previous)
        if caught:
            signal.raise_signal(signal.SIGINT)  # delivered to the restored handler: KeyboardInterrupt by default


class RunStore:
    """A run's SQLite file; :meth:`create` a new one or :meth:`open` an existing one."""

    def __init__(self, path: str | Path, connection: sqlite3.Connection):
        self.path = Path(path)
        self._db = connection

    @classmethod
    def _connect(cls, path: Path) -> sqlite3.Connection:
        db = sqlite3.connect(path, isolation_level=None, timeout=30.0)
        db.execute("PRAGMA journal_mode=WAL")
        db.execute("PRAGMA synchronous=NORMAL")
        return db

    @classmethod
    def create(cls, path: str | Path, meta: Mapping[str, Any]) -> "RunStore":
        """A new store at ``path`` (which must not exist) with the run's metadata."""
        path = Path(path)
        if path.exists():
            raise FileExistsError(f"run store {path} already exists; pass resume=True to continue that run "
                                  f"or choose a new path")
        store = cls(path, cls._connect(path))
        with store._transaction() as db:
            for statement in filter(str.strip, _SCHEMA.split(";")):
                db.execute(statement)
            db.executemany("INSERT INTO meta VALUES (?, ?)", [(k, _json(normalise(v))) for k, v in meta.items()])
        return store

    @classmethod
    def open(cls, path: str | Path) -> "RunStore":
        """An existing store (raises ``FileNotFoundError`` / ``ValueError`` if it is missing or not a store)."""
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no run store at {path}")
        try:
            store = cls(path, cls._connect(path))
            tables = {r[0] for r in store._db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as exc:  # not SQLite at all, or a damaged file
            raise ValueError(f"{path} is not a readable run store: {exc}") from exc
        if not {"meta", "evaluations", "checkpoints"} <= tables:
            store.close()
            raise ValueError(f"{path} is not a hexapod-gym run store")
        return store

    @contextmanager
    def _transaction(self):
        with _sigint_deferred():
            self._db.execute("BEGIN IMMEDIATE")
            try:
                yield self._db
            except BaseException:
                self._db.execute("ROLLBACK")
                raise
            self._db.execute("COMMIT")

    # -- metadata ------------------------------------------------------------------------------------
    @property
    def meta(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self._db.execute("SELECT key, value FROM meta")}

    def set_meta(self, key: str, value) -> None:
        with self._transaction() as db:
            db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, _json(normalise(value))))

    # -- evaluations ---------------------------------------------------------------------------------
    def write_evaluation(self, r: EvaluationRecord) -> None:
        row = (r.eval, r.generation, _json(np.asarray(r.x, float).tolist()), _json(normalise(r.parameters)),
               _json(normalise(r.objectives)), r.fitness, _json(list(r.flags)), r.error, r.attempts,
               r.eval_time_s, r.wall_time_s, r.completed_at)
        with self._transaction() as db:
            db.execute("INSERT INTO evaluations VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)", row)

    def evaluations(self) -> dict[int, EvaluationRecord]:
        """Every stored evaluation by index."""
        rows = self._db.execute("SELECT * FROM evaluations ORDER BY eval")
        return {row[0]: EvaluationRecord(row[0], row[1], np.array(json.loads(row[2]), float), json.loads(row[3]),
                                         json.loads(row[4]), row[5], tuple(json.loads(row[6])), row[7], row[8],
                                         row[9], row[10], row[11]) for row in rows}

    def count(self) -> int:
        return self._db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]

    # -- checkpoints ---------------------------------------------------------------------------------
    def write_checkpoint(self, generation: int, n_told: int, state: dict) -> None:
        blob = cloudpickle.dumps(state)
        with self._transaction() as db:
            db.execute("DELETE FROM checkpoints")
            db.execute("INSERT INTO checkpoints VALUES (?, ?, ?, ?)", (generation, n_told, blob, time.time()))

    def latest_checkpoint(self) -> Checkpoint | None:
        row = self._db.execute("SELECT generation, n_told, state FROM checkpoints ORDER BY generation DESC "
                               "LIMIT 1").fetchone()
        if row is None:
            return None
        return Checkpoint(row[0], row[1], pickle.loads(row[2]))

    def elapsed_s(self) -> float:
        """Run time already spent in earlier sessions (the latest ``wall_time_s`` stored)."""
        value = self._db.execute("SELECT MAX(wall_time_s) FROM evaluations").fetchone()[0]
        return 0.0 if value is None or not math.isfinite(value) else float(value)

    def close(self) -> None:
        """Close the connection (SQLite folds the WAL into the main file when the last one closes)."""
        if self._db is not None:
            self._db.close()
            self._db = None

    def __enter__(self) -> "RunStore":
        return self

    def __exit__(self, *exc) -> None:
        self.close()
