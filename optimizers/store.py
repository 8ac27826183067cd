"""The run store: one SQLite file (standard library, WAL journal) per optimisation run.

Tables:

``meta``         ``key → JSON value``: ``problem`` (``problem.describe()``), ``optimizer``, ``options``, ``seed``,
                 ``budget``, ``versions``, ``created_at`` (Unix s), ``status`` (``running``/``complete``/
                 ``stopped``/``interrupted``/``failed``), ``told`` (see *Consistency*) and ``recoveries``
                 (what :meth:`RunStore.open` found wrong and reported, with the time).
``evaluations``  one row per completed evaluation, committed in its own transaction as it completes:
                 ``eval`` (index in ask order), ``generation``, ``x`` (the optimised vector, JSON, exact
                 floats), ``parameters`` and ``objectives`` (JSON objects), ``fitness``, ``flags`` (JSON
                 list), ``error`` (traceback text or NULL), ``attempts``, ``eval_time_s``, ``wall_time_s``
                 (run time when it completed, summed over sessions), ``completed_at`` (Unix s), and
                 ``digest``: the row's checksum (*Integrity*).
``checkpoints``  the optimiser's ``state_dict()`` (cloudpickle) after the ``tell`` of ``generation``,
                 with ``n_told`` evaluations told so far, its time and its ``digest``; only the latest is kept.

Durability.  WAL with ``synchronous=NORMAL``: a committed evaluation survives the death of the process
(SIGKILL); a power failure can lose the last commits but never corrupts the file.  Commits go to the
write-ahead log ``<store>-wal`` first; after each generation's checkpoint, after :meth:`RunStore.create`
and at :meth:`RunStore.close` the log is folded into the main file (``PRAGMA wal_checkpoint(TRUNCATE)``,
which waits for readers in the middle of a read).  So the main file *alone* holds every evaluation up to
the last checkpointed generation, whenever the process dies; only the generation in flight lives in the
log until then (each fold costs about one fsync per generation).  :meth:`RunStore.export` writes a
self-contained copy at any time (SQLite's backup API, consistent even while a run writes); copy that, not the
live file.  Writes are made with SIGINT and SIGTERM
deferred, so neither interrupts a transaction half-way.

One writer.  A writer (:meth:`RunStore.create`, ``open(write=True)``) holds an exclusive ``flock`` on the
small file ``<store>-lock`` next to the store (released by the kernel when the process dies); a second
writer gets :class:`StoreBusyError` at once.  The writer also keeps in that file, as text, the number of
evaluations it has committed (rewritten after each commit, no fsync: it survives a SIGKILL like the
commits do; a death between a commit and its count leaves the count one short, so a loss is then
under-counted by one, never invented).  On systems without ``fcntl`` (Windows) there is neither lock nor count.

Consistency.  What can go wrong after a crash, and what :meth:`RunStore.open` does about it (checked while
no writer is alive; it warns with a :class:`StoreRecoveryWarning`, and ``write=True`` also records the
report in ``meta["recoveries"]``; a resume then evaluates the lost evaluations again):

- *The log is lost* (the main file copied alone, or ``-wal`` deleted) or *torn* (truncated, a frame
  damaged): SQLite itself replays what is intact and silently drops the rest.  The count in ``-lock``
  against the rows stored tells exactly how many committed evaluations were lost; only evaluations of the
  generation in flight can be (the main file holds everything up to the last checkpoint).  Without the
  ``-lock`` file (copied with the main file alone) the loss is reported as possible, not counted: when the
  run did not close the store (``status`` ``running``), its log is missing (or empty) or torn, and the store holds
  no evaluation beyond its checkpoint.  A torn log is recognised by reading its frame headers and
  checksums before SQLite does (the WAL format, https://www.sqlite.org/fileformat.html#the_write_ahead_log):
  a partial frame, a damaged frame of the current log, or a damaged header.  A log cut exactly at a
  transaction boundary is seen only through the count.
- *Rows are missing or changed* (a damaged main file, a store edited by hand): see *Integrity*.

Integrity.  The store proves its own content.  Every evaluation row carries ``digest``, a SHA-256 of all its
other columns, each with its type and length (so a bit flipped in ``x``, an objective, a parameter name, the
fitness, the flags, the error text, a time, or a column turned from TEXT to BLOB, changes it); the
checkpoint carries one of its generation, count, state and time; and at each checkpoint ``meta["told"]``
records the generation, ``n_told`` and a SHA-256 chained over the told generations' row checksums, so a
deleted, added or reordered told row is seen too.  :meth:`RunStore.problems` checks all of it (and
SQLite's ``quick_check``) in one read transaction and names the first damaged row first;
``open(write=True)`` refuses a store with any problem (:class:`StoreError`, one line: such a store cannot be
resumed exactly), :meth:`RunStore.export` refuses to copy one, and ``hexapod-gym store-check`` prints them
all.  A store written without checksums (an earlier hexapod-gym) is refused, not trusted.  ``meta`` is not
checksummed: a changed identity (problem, optimiser, options, seed, budget) is refused by the resume's own
comparison, a changed ``told`` by the chain.

Reading changes nothing.  :meth:`RunStore.open` reads through a read-only connection (no switch to WAL, no
fold of the log, no ``-lock`` file created for a reader); with the lock held and no log to replay, SQLite
reads the file as it is and creates no ``-wal``/``-shm`` either (a reader's shared lock keeps a writer from
starting meanwhile: it gets :class:`StoreBusyError`).  A writer's checks all run read-only, so a refused resume
leaves every file byte for byte as it was; only then is the store opened for writing.
"""

from __future__ import annotations

import json
import math
import os
import pickle
import signal
import sqlite3
import threading
import time
import warnings
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import cloudpickle
import numpy as np

from . import integrity
from .wal import WalState, inspect_wal

try:
    import fcntl
except ImportError:  # Windows: no writer lock
    fcntl = None

__all__ = ["RunStore", "StoredEvaluation", "Checkpoint", "StoreError", "StoreBusyError",
           "StoreExistsError",
           "StoreRecoveryWarning", "inspect_wal"]

_SCHEMA = """
CREATE TABLE IF NOT EXISTS meta (key TEXT PRIMARY KEY, value TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS evaluations (
    eval INTEGER PRIMARY KEY, generation INTEGER NOT NULL, x TEXT NOT NULL, parameters TEXT NOT NULL,
    objectives TEXT NOT NULL, fitness REAL NOT NULL, flags TEXT NOT NULL, error TEXT, attempts INTEGER NOT NULL,
    eval_time_s REAL NOT NULL, wall_time_s REAL NOT NULL, completed_at REAL NOT NULL, digest TEXT NOT NULL);
CREATE TABLE IF NOT EXISTS checkpoints (
    generation INTEGER PRIMARY KEY, n_told INTEGER NOT NULL, state BLOB NOT NULL, created_at REAL NOT NULL,
    digest TEXT NOT NULL);
"""
_TABLES = {"meta", "evaluations", "checkpoints"}


class StoreError(ValueError):
    """A run store that cannot be used as asked (damaged, inconsistent, read-only, not a store); names it."""

    def __init__(self, path, message: str):
        super().__init__(message)
        self.path = Path(path)


class StoreBusyError(StoreError):
    """Another process is writing the store (a second resume of a run that is still running)."""


class StoreExistsError(FileExistsError):
    """``create`` of a store that exists; ``path`` is the store (the CLI says ``--resume RUN_DIR``)."""

    def __init__(self, path):
        super().__init__(f"run store {path} already exists; pass resume=True to continue that run or choose a new path")
        self.path = Path(path)


class StoreRecoveryWarning(UserWarning):
    """What :meth:`RunStore.open` found lost or damaged after a crash (see the module docstring)."""


@dataclass
class StoredEvaluation:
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


_DEFERRED = (signal.SIGINT, signal.SIGTERM)


@contextmanager
def _signals_deferred():
    """Hold a Ctrl-C or SIGTERM that arrives during a write until the write is over (main thread only)."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    caught = []
    previous = {sig: signal.signal(sig, lambda *args: caught.append(args[0])) for sig in _DEFERRED}
    try:
        yield
    finally:
        for sig, handler in previous.items():
            signal.signal(sig, handler)
        for sig in dict.fromkeys(caught):
            signal.raise_signal(sig)  # delivered to the restored handler (KeyboardInterrupt for SIGINT)


def _in_wal_mode(path: Path) -> bool:
    """The database header says WAL (file format: bytes 18–19 are 2), read without opening the file in SQLite."""
    try:
        with open(path, "rb") as f:
            header = f.read(20)
    except OSError:
        return False
    return len(header) == 20 and header[:16] == b"SQLite format 3\x00" and header[18] == 2


class RunStore:
    """A run's SQLite file; :meth:`create` a new one or :meth:`open` an existing one."""

    def __init__(self, path: str | Path, connection: sqlite3.Connection, lock_fd: int | None = None, *,
                 writer: bool = False):
        self.path = Path(path)
        self._db = connection
        self._lock_fd = lock_fd
        self.writer = writer
        self._committed = 0
        self._told = None  # meta["told"] as this writer last wrote or verified it

    # -- opening -------------------------------------------------------------------------------------
    @classmethod
    def _connect(cls, path: Path) -> tuple[sqlite3.Connection, str]:
        """A writer's connection, in WAL mode, and the journal mode the file was in before."""
        db = sqlite3.connect(path, isolation_level=None, timeout=30.0)
        try:
            before = db.execute("PRAGMA journal_mode").fetchone()[0]
            db.execute("PRAGMA journal_mode=WAL")
            db.execute("PRAGMA synchronous=NORMAL")
        except BaseException:
            db.close()
            raise
        return db, before

    @staticmethod
    def _connect_read_only(path: Path, immutable: bool) -> sqlite3.Connection:
        """A connection that cannot change the file: no journal-mode switch, no fold of the log, no file
        created.  ``immutable`` (only when no writer can appear and there is no log to replay): not even the
        ``-shm``/``-wal`` a read-only reader of a WAL file otherwise leaves."""
        uri = path.resolve().as_uri() + "?mode=ro" + ("&immutable=1" if immutable else "")
        return sqlite3.connect(uri, uri=True, isolation_level=None, timeout=30.0)

    @staticmethod
    def _lock(path: Path, exclusive: bool) -> int | None:
        """A ``flock`` on ``<store>-lock`` (the fd), ``None`` without fcntl or (a reader) without the file;
        busy: raise (a writer) / ``-1`` (a reader).  Only a writer creates the file."""
        if fcntl is None:
            return None
        lock_path = Path(str(path) + "-lock")
        try:
            fd = os.open(lock_path, os.O_RDWR | os.O_CREAT, 0o644) if exclusive else os.open(lock_path, os.O_RDONLY)
        except OSError as exc:
            if exclusive:
                raise StoreError(path, f"run store {path}: cannot create its lock file {lock_path} "
                                       f"({exc.strerror})") from exc
            return None
        try:
            fcntl.flock(fd, (fcntl.LOCK_EX if exclusive else fcntl.LOCK_SH) | fcntl.LOCK_NB)
        except BlockingIOError:
            os.close(fd)
            if exclusive:
                raise StoreBusyError(path, f"another process is writing run store {path} (or reading it, to check "
                                           f"or export it); wait for it to end (or stop it) before resuming") from None
            return -1
        return fd

    @staticmethod
    def _unlock(fd: int | None) -> None:
        if fd is not None and fd >= 0:
            os.close(fd)  # closing the descriptor releases the flock

    @classmethod
    def create(cls, path: str | Path, meta: Mapping[str, Any]) -> RunStore:
        """A new store at ``path`` (which must not exist; its directory must) with the run's metadata."""
        path = Path(path)
        if not path.parent.is_dir():
            raise FileNotFoundError(f"run store {path}: directory {path.parent} does not exist")
        lock_existed = Path(f"{path}-lock").exists()
        fd = cls._lock(path, exclusive=True)
        try:
            if path.exists():
                raise StoreExistsError(path)
            try:
                store = cls(path, cls._connect(path)[0], fd, writer=True)
            except sqlite3.DatabaseError as exc:
                raise _store_error(path, exc) from exc
        except BaseException:
            if not lock_existed:
                Path(f"{path}-lock").unlink(missing_ok=True)
            cls._unlock(fd)
            raise
        with store._transaction() as db:
            for statement in filter(str.strip, _SCHEMA.split(";")):
                db.execute(statement)
            db.executemany("INSERT INTO meta VALUES (?, ?)", [(k, _json(normalise(v))) for k, v in meta.items()])
        _write_counter(fd, 0)
        store.fold_wal()  # the schema and the metadata in the main file from the start
        return store

    @classmethod
    def open(cls, path: str | Path, *, write: bool = False,
             check: Callable[[dict[str, Any]], None] | None = None) -> RunStore:
        """An existing store; ``write=True`` to continue writing it (one writer at a time).

        The file is first opened read-only; a writer's checks all pass before anything is written: the
        store's integrity (:meth:`problems`: every row's and the checkpoint's checksum, the told chain,
        SQLite's own check), then ``check(meta)`` (the caller's, e.g. that the run is the one asked for;
        it raises to refuse).  A refused open changes no file.  Raises ``FileNotFoundError`` if it is
        missing, :class:`StoreError` if it is not a run store or (with ``write``) it is damaged, naming the
        first problem, :class:`StoreBusyError` if another process writes it; warns
        (:class:`StoreRecoveryWarning`) about a lost or torn log (module docstring).
        """
        path = Path(path)
        if not path.is_file():
            raise FileNotFoundError(f"no run store at {path}")
        lock_existed = Path(f"{path}-lock").exists()
        fd = cls._lock(path, exclusive=True) if write else None
        try:
            store = cls._open_locked(path, fd, write, check)
        except BaseException:
            if not lock_existed:  # a refused open leaves no file behind, not even its lock file
                Path(f"{path}-lock").unlink(missing_ok=True)
            cls._unlock(fd)
            raise
        return store

    @classmethod
    def _open_locked(cls, path: Path, fd, write: bool, check) -> RunStore:
        probe = fd if write else cls._lock(path, exclusive=False)
        no_writer = probe != -1  # a live writer's log is in use: nothing to judge
        wal = inspect_wal(path) if no_writer else WalState(True)
        committed = _read_counter(probe) if no_writer else None
        # With the lock held (a writer's, or a reader's shared one, which keeps writers out while it reads) and
        # no log to replay, the file is read as it is: SQLite then creates no -wal or -shm next to it.
        # Without a lock file (a copied store) there is no writer to keep out: read as it is too.
        lock_file = fcntl is not None and Path(f"{path}-lock").exists()
        immutable = (probe is not None and probe >= 0 or (fcntl is not None and not lock_file)) and not wal.size
        in_wal_mode = _in_wal_mode(path)
        if not write and not (immutable and probe is not None):
            cls._unlock(probe)
            probe = None
        try:
            db = cls._connect_read_only(path, immutable=immutable)
        except sqlite3.DatabaseError as exc:
            cls._unlock(None if write else probe)
            raise StoreError(path, f"{path} is not a readable run store: {exc}") from exc
        store = cls(path, db, None if write else probe, writer=False)
        try:
            store._check_tables(wal)
            reports = store._recovery_reports(wal, in_wal_mode, committed) if no_writer else []
            if write:
                problems = store.problems(limit=1)
                if problems:
                    raise StoreError(path, f"run store {path} is damaged: {problems[0]}; it cannot be resumed "
                                           f"(hexapod-gym store-check lists every problem)")
                if check is not None:
                    check(store.meta)
                told = store.meta.get("told")
                n_rows = store.count()
        except sqlite3.DatabaseError as exc:
            store._close_read_only(write)
            raise StoreError(path, f"run store {path} is damaged: SQLite cannot read it ({exc})") from exc
        except BaseException:
            store._close_read_only(write)
            raise
        for message in reports:
            warnings.warn(message, StoreRecoveryWarning, stacklevel=3)
        if not write:
            return store
        store._db.close()  # every check passed: now, and only now, open it for writing
        try:
            store._db = cls._connect(path)[0]
        except sqlite3.DatabaseError as exc:
            raise _store_error(path, exc) from exc
        store._lock_fd, store.writer = fd, True
        if reports:
            store.set_meta("recoveries", store.meta.get("recoveries", [])
                           + [{"at": time.time(), "report": m} for m in reports])
        store._told = dict(told) if isinstance(told, Mapping) else None
        store._committed = n_rows  # what was lost is reported; count from what is there
        _write_counter(fd, store._committed)
        return store

    def _close_read_only(self, write: bool) -> None:
        """Close the checking connection (and a reader's shared lock; a writer's lock is the caller's)."""
        self._db.close()
        if not write:
            self._unlock(self._lock_fd)
            self._lock_fd = None

    def _check_tables(self, wal: WalState) -> None:
        path = self.path
        try:
            tables = {r[0] for r in self._db.execute("SELECT name FROM sqlite_master WHERE type='table'")}
        except sqlite3.DatabaseError as exc:  # not SQLite at all, or a damaged file
            raise StoreError(path, f"{path} is not a readable run store: {exc}") from exc
        if _TABLES <= tables:
            return
        if not tables and not wal.exists:
            raise StoreError(path, f"{path} holds no run-store tables: an empty SQLite file (a store copied "
                                   f"without its write-ahead log {path.name}-wal?)")
        if "evaluations" in tables:
            raise StoreError(path, f"run store {path} is damaged: its table(s) "
                                   f"{', '.join(sorted(_TABLES - tables))} are missing")
        raise StoreError(path, f"{path} is not a hexapod-gym run store")

    def _recovery_reports(self, wal: WalState, in_wal_mode: bool, committed: int | None) -> list[str]:
        """What was lost, in words (module docstring, *Consistency*); empty if nothing is known lost."""
        rows = self.count()
        row = self._db.execute("SELECT generation, n_told FROM checkpoints ORDER BY generation DESC LIMIT 1").fetchone()
        n_told = 0 if row is None else row[1]
        since = "since the start of the run" if row is None else f"after generation {row[0]}, {n_told} told"
        running = self.meta.get("status") == "running"
        # an empty log is as good as a missing one: any reader, even a read-only one, creates it anew
        log = (f"its write-ahead log {self.path.name}-wal is missing or empty" if wal.size == 0 and in_wal_mode
               and running else f"its write-ahead log is torn: {wal.reason}" if wal.torn else "")
        again = f"{rows} evaluations remain and a resume evaluates the lost ones again"
        if committed is not None:  # the writer's own count of its commits: the loss is known exactly
            if committed <= rows:
                return []
            where = (f"they were in the generation in flight, {since}" if rows >= n_told
                     else "some had been told: the main file was damaged or edited")
            return [f"run store {self.path}: {committed - rows} of the {committed} evaluations the run committed are "
                    f"lost ({log or 'the file changed after the run wrote it'}; {where}); {again}"]
        if not running or not log or rows > n_told:
            return []  # closed cleanly, or the log was folded in (rows beyond the checkpoint are there)
        return [f"run store {self.path}: {log} and the run did not close the store: evaluations of the "
                f"generation in flight ({since}) may be lost (without {self.path.name}-lock their number is "
                f"unknown; none, if the run was killed right after its checkpoint); {again}"]

    def problems(self, limit: int | None = None) -> list[str]:
        """What is wrong with the store, one sentence per problem (at most ``limit``); empty if it is healthy.

        Checked, in one read transaction (:func:`optimizers.integrity.problems`): that it carries checksums
        at all; SQLite's ``quick_check``; each evaluation row's checksum against its full content, in index
        order, so the first damaged row comes first; the checkpoint's checksum; that every told evaluation
        is there; and the chained digest of the told generations against the one the checkpoint recorded.
        """
        return integrity.problems(self._db, limit)

    @contextmanager
    def _transaction(self):
        with _signals_deferred():
            try:
                self._db.execute("BEGIN IMMEDIATE")
                try:
                    yield self._db
                except BaseException:
                    self._db.execute("ROLLBACK")
                    raise
                self._db.execute("COMMIT")
            except sqlite3.DatabaseError as exc:
                raise _store_error(self.path, exc) from exc

    def fold_wal(self) -> None:
        """Copy the write-ahead log into the main file and empty it (``PRAGMA wal_checkpoint(TRUNCATE)``)."""
        try:
            busy, _, _ = self._db.execute("PRAGMA wal_checkpoint(TRUNCATE)").fetchone()
        except sqlite3.DatabaseError as exc:
            raise _store_error(self.path, exc) from exc
        if busy:  # a reader kept a read transaction open for the whole busy timeout
            warnings.warn(f"run store {self.path}: a reader kept the write-ahead log busy; the main file "
                          f"lags behind it until the next checkpoint", StoreRecoveryWarning, stacklevel=2)

    # -- metadata ------------------------------------------------------------------------------------
    @property
    def meta(self) -> dict[str, Any]:
        return {k: json.loads(v) for k, v in self._db.execute("SELECT key, value FROM meta")}

    def set_meta(self, key: str, value) -> None:
        with self._transaction() as db:
            db.execute("INSERT OR REPLACE INTO meta VALUES (?, ?)", (key, _json(normalise(value))))

    # -- evaluations ---------------------------------------------------------------------------------
    def write_evaluation(self, r: StoredEvaluation) -> None:
        # Python types only, as they read back (the checksum is of what the row holds)
        row = (int(r.eval), int(r.generation), _json(np.asarray(r.x, float).tolist()), _json(normalise(r.parameters)),
               _json(normalise(r.objectives)), float(r.fitness), _json(list(r.flags)),
               None if r.error is None else str(r.error), int(r.attempts), float(r.eval_time_s),
               float(r.wall_time_s), float(r.completed_at))
        with self._transaction() as db:
            db.execute("INSERT INTO evaluations VALUES (?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?, ?)",
                       (*row, integrity.digest(row)))
        self._committed += 1
        _write_counter(self._lock_fd, self._committed)

    def evaluations(self) -> dict[int, StoredEvaluation]:
        """Every stored evaluation by index."""
        rows = self._db.execute("SELECT * FROM evaluations ORDER BY eval")
        return {row[0]: StoredEvaluation(row[0], row[1], np.array(json.loads(row[2]), float), json.loads(row[3]),
                                         json.loads(row[4]), row[5], tuple(json.loads(row[6])), row[7], row[8],
                                         row[9], row[10], row[11]) for row in rows}

    def count(self) -> int:
        return self._db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]

    # -- checkpoints ---------------------------------------------------------------------------------
    def write_checkpoint(self, generation: int, n_told: int, state: dict) -> None:
        """Replace the checkpoint, record the told evaluations' digest, and fold the log into the main file."""
        blob = cloudpickle.dumps(state)
        with self._transaction() as db:
            told = self._told
            if not (isinstance(told, Mapping) and isinstance(told.get("n_told"), int) and told["n_told"] <= n_told):
                told = {"n_told": 0, "sha256": ""}  # the first checkpoint: the chain starts
            told = {"generation": generation, "n_told": n_told,
                    "sha256": integrity.told_digest(db, n_told, told["n_told"], told["sha256"])}
            db.execute("DELETE FROM checkpoints")
            row = (int(generation), int(n_told), blob, time.time())
            db.execute("INSERT INTO checkpoints VALUES (?, ?, ?, ?, ?)", (*row, integrity.digest(row)))
            db.execute("INSERT OR REPLACE INTO meta VALUES ('told', ?)", (_json(told),))
        self._told = told
        self.fold_wal()

    def latest_checkpoint(self) -> Checkpoint | None:
        """The latest checkpoint; a :class:`StoreError` naming the store if its blob cannot be read."""
        row = self._db.execute("SELECT generation, n_told, state, created_at, digest FROM checkpoints ORDER BY "
                               "generation DESC LIMIT 1").fetchone()
        if row is None:
            return None
        if integrity.digest(row[:4]) != row[4]:
            raise StoreError(self.path, f"run store {self.path}: the optimiser checkpoint of generation {row[0]} does "
                                        f"not match its checksum; the store is damaged")
        try:
            state = pickle.loads(row[2])
        except Exception as exc:  # UnpicklingError, EOFError, a missing class...: all mean "unreadable"
            raise StoreError(self.path, f"run store {self.path}: the optimiser checkpoint of generation {row[0]} "
                                        f"cannot be read ({type(exc).__name__}: {exc}); the store is damaged") from exc
        return Checkpoint(row[0], row[1], state)

    def elapsed_s(self) -> float:
        """Run time already spent in earlier sessions (the latest ``wall_time_s`` stored)."""
        value = self._db.execute("SELECT MAX(wall_time_s) FROM evaluations").fetchone()[0]
        return 0.0 if value is None or not math.isfinite(value) else float(value)

    # -- copies --------------------------------------------------------------------------------------
    def export(self, destination: str | Path) -> Path:
        """A self-contained copy of the store at ``destination`` (which must not exist): SQLite's backup API,
        a consistent snapshot even while a run writes, in rollback-journal mode (one file, no ``-wal``)."""
        destination = Path(destination)
        problems = self.problems(limit=1)
        if problems:
            raise StoreError(self.path, f"cannot export run store {self.path}: it is damaged: {problems[0]} "
                                        f"(hexapod-gym store-check lists every problem)")
        if destination.exists():
            raise FileExistsError(f"cannot export run store {self.path}: {destination} already exists")
        if not destination.parent.is_dir():
            raise FileNotFoundError(f"cannot export run store {self.path}: directory {destination.parent} "
                                    "does not exist")
        out = sqlite3.connect(destination)
        try:
            self._db.backup(out)
            out.execute("PRAGMA journal_mode=DELETE")
        except BaseException:
            out.close()
            destination.unlink(missing_ok=True)
            raise
        out.close()
        return destination

    def close(self) -> None:
        """Fold the log into the main file (a writer), close the connection and release the writer lock."""
        if self._db is not None:
            try:
                if self.writer:
                    self.fold_wal()
            except StoreError as exc:  # the commits are safe in the log; say so instead of hiding another error
                warnings.warn(f"{exc}; the main file lags behind its write-ahead log, keep both files",
                              StoreRecoveryWarning, stacklevel=2)
            finally:
                self._db.close()
                self._db = None
                self._unlock(self._lock_fd)
                self._lock_fd = None

    def __enter__(self) -> RunStore:
        return self

    def __exit__(self, *exc) -> None:
        self.close()


_COUNTER_WIDTH = 21  # "%20d\n"


def _write_counter(fd: int | None, n: int) -> None:
    """Write the writer's count of committed evaluations into its lock file (SIGKILL-safe: no fsync needed)."""
    if fd is not None and fd >= 0:
        os.pwrite(fd, f"{n:20d}\n".encode(), 0)


def _read_counter(fd: int | None) -> int | None:
    if fd is None or fd < 0:
        return None
    text = os.pread(fd, _COUNTER_WIDTH, 0).decode(errors="replace").strip()
    return int(text) if text.isdigit() else None


def _store_error(path, exc: sqlite3.DatabaseError) -> StoreError:
    """A one-line error naming the store for an SQLite failure."""
    text = str(exc)
    if "readonly" in text or "read-only" in text:
        return StoreError(path, f"run store {path} is read-only ({text}); a run needs to write its store")
    if "unable to open" in text:
        return StoreError(path, f"run store {path} cannot be opened ({text})")
    return StoreError(path, f"run store {path}: {text}")
