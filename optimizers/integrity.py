"""The run store's integrity: the checksum each row and checkpoint carries, the chain over the told generations,
and the check of a store against them (:meth:`optimizers.store.RunStore.problems`; the rules are in the
store's module docstring, *Integrity*)."""

from __future__ import annotations

import hashlib
import json
import sqlite3
from collections.abc import Mapping

__all__ = ["digest", "told_digest", "problems"]


def digest(values) -> str:
    """SHA-256 of a row's values, each with its type and length (so a TEXT turned BLOB, or a REAL turned
    INTEGER, changes it as surely as a changed digit): the checksum each row and checkpoint carries."""
    h = hashlib.sha256()
    for v in values:
        data = bytes(v) if isinstance(v, (bytes, memoryview)) else repr(v).encode()
        h.update(f"{type(v).__name__}:{len(data)}:".encode())
        h.update(data)
    return h.hexdigest()


def told_digest(db: sqlite3.Connection, n_told: int, start: int = 0, previous: str = "") -> str:
    """SHA-256 chained over the told generations: each generation's rows (index, generation and the row's own
    checksum, which covers all its content) hashed onto the digest of the generations before.
    ``start``/``previous`` continue a chain from the digest of the first ``start`` evaluations (each
    checkpoint adds one generation, so a run hashes each row once)."""
    chain, h, current = previous, None, None
    for row in db.execute("SELECT eval, generation, digest FROM evaluations WHERE eval >= ? AND eval < ? "
                          "ORDER BY eval", (start, n_told)):
        if row[1] != current:
            if h is not None:
                chain = h.hexdigest()
            h, current = hashlib.sha256(chain.encode()), row[1]
        h.update(f"{row[0]}|{row[1]}|{row[2]}\n".encode())
    return chain if h is None else h.hexdigest()


def _meta(db: sqlite3.Connection) -> dict:
    return {k: json.loads(v) for k, v in db.execute("SELECT key, value FROM meta")}


def problems(db: sqlite3.Connection, limit: int | None = None) -> list[str]:
    """What is wrong with the store, one sentence per problem (at most ``limit``); empty if it is healthy.

    Checked, in one read transaction: that it carries checksums at all; SQLite's ``quick_check``; each
    evaluation row's checksum against its full content (``x``, parameters, objectives, fitness, flags,
    error, attempts, times), in index order, so the first damaged row comes first; the checkpoint's
    checksum against its generation, count and state; that every told evaluation is there; and the
    chained digest of the told generations against the one the checkpoint recorded.
    """
    found: list[str] = []

    def full() -> bool:
        return limit is not None and len(found) >= limit

    try:
        db.execute("BEGIN")
        try:
            columns = {t: [r[1] for r in db.execute(f"PRAGMA table_info({t})")] for t in ("evaluations",
                                                                                          "checkpoints")}
            if any(cols[-1:] != ["digest"] for cols in columns.values()):
                return ["it carries no checksums (written by an earlier hexapod-gym), so its integrity cannot "
                        "be proved; start a new run"]
            check = [r[0] for r in db.execute("PRAGMA quick_check")]
            if check != ["ok"]:
                found.append(f"SQLite finds the file damaged ({'; '.join(check[:3])})")
                if full():
                    return found
            bad = 0
            for row in db.execute("SELECT * FROM evaluations ORDER BY eval"):
                if digest(row[:-1]) != row[-1]:
                    bad += 1
                    if limit is None or len(found) < limit:
                        found.append(f"the row of evaluation {row[0]!r} (generation {row[1]!r}) does not match "
                                     f"its checksum" + (" (the first damaged row)" if bad == 1 else ""))
                    if full():
                        return found
            checkpoint = db.execute("SELECT generation, n_told, state, created_at, digest FROM checkpoints "
                                    "ORDER BY generation DESC LIMIT 1").fetchone()
            told = _meta(db).get("told")
            if checkpoint is None:
                if isinstance(told, Mapping) and told.get("n_told"):
                    found.append(f"its checkpoint of generation {told.get('generation')} is missing")
                return found[:limit]
            generation, n_told = checkpoint[0], checkpoint[1]
            if digest(checkpoint[:4]) != checkpoint[4]:
                found.append(f"its checkpoint of generation {generation!r} does not match its checksum")
                return found[:limit]
            stored = db.execute("SELECT COUNT(*) FROM evaluations WHERE eval < ?", (n_told,)).fetchone()[0]
            if stored != n_told:
                found.append(f"its checkpoint of generation {generation} has told {n_told} evaluations but only "
                             f"{stored} of them are stored")
            elif not (isinstance(told, Mapping) and (told.get("generation"), told.get("n_told"))
                      == (generation, n_told)):
                found.append(f"the digest of the evaluations told up to generation {generation} is missing "
                             f"or names another generation")
            elif told.get("sha256") != told_digest(db, n_told):
                found.append(f"the {n_told} evaluations told up to generation {generation} are not those "
                             f"its checkpoint recorded")
        finally:
            db.execute("COMMIT")
    except sqlite3.DatabaseError as exc:
        found.append(f"SQLite cannot read it ({exc})")
    except ValueError as exc:  # a meta value that is no longer JSON
        found.append(f"its metadata cannot be read ({exc})")
    return found[:limit] if limit is not None else found
