"""Crash and restart of a run store: kill a run at many points, damage what it leaves, resume, and count.

Each attempt runs ``minimize`` (PSO, popsize 8, budget 60, seed 3) in a child process on a cheap stand-in
problem (a quadratic that sleeps ``--sleep`` seconds per evaluation), stops it once the store holds a
random number of evaluations (synchronised on the store's row count, read through a read-only
connection), then resumes the run in this process and compares its history with an uninterrupted run's,
bit for bit except the timing columns.  The truth about what was committed is read right after the kill,
through a read-only connection that does not fold or delete the log.  Scenarios:

``sigkill``            SIGKILL; the store is left as it is.
``main-file-only``     SIGKILL; only ``store.sqlite`` is copied elsewhere and resumed (no ``-wal``, no ``-lock``).
``torn-wal``           SIGKILL; the ``-wal`` is truncated at a random byte.
``concurrent-resume``  SIGKILL; then two resumes start at the same moment, in two processes.
``sigterm``            SIGTERM to a run with 2 worker processes; every worker must be gone within 10 s.
``sigkill-workers``    SIGKILL of a run with 2 worker processes; every worker must be gone within 5 s.

An attempt *fails* if the resumed history differs from the uninterrupted one, an evaluation is stored
twice, an evaluation that had been told is lost, a loss is not reported (or reported wrongly where the
count is known: with ``-lock``), a worker survives, a concurrent loser fails with another message than
"another process is writing run store …", or the status after SIGTERM is not ``interrupted``.
*Evaluations lost* counts committed evaluations the damage removed (only the generation in flight can
lose any; they are reported and evaluated again).

    python benchmarks/reliability_store.py [--attempts 10] [--quick] [--seed 0]
"""

from __future__ import annotations

import argparse
import os
import re
import shutil
import signal
import sqlite3
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

import numpy as np

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))

import optimizers  # noqa: E402
from optimizers import TIMING_COLUMNS, QuadraticProblem, RunStore  # noqa: E402
from optimizers.store import StoreRecoveryWarning  # noqa: E402

BUDGET, POPSIZE, SEED = 60, 8, 3


class SleepyQuadratic(QuadraticProblem):
    """The stand-in: a 4-parameter quadratic that sleeps ``sleep_s`` per evaluation (not in ``describe``)."""

    def __init__(self, sleep_s: float = 0.0):
        super().__init__(4, x0=np.ones(4))
        self.sleep_s = sleep_s

    def evaluate(self, x):
        self.calls = getattr(self, "calls", 0) + 1
        if self.sleep_s:
            time.sleep(self.sleep_s)
        return super().evaluate(x)

    def describe(self):
        return {**super().describe(), "class": "QuadraticProblem"}


def _run(store, sleep_s, executor="serial", workers=1, resume=False):
    return optimizers.minimize(SleepyQuadratic(sleep_s), BUDGET, optimizer="pso", options={"popsize": POPSIZE},
                               seed=SEED, executor=executor, n_workers=workers, store=store, resume=resume,
                               progress=False)


def _child(args) -> int:
    """``--child STORE SLEEP EXECUTOR WORKERS RESUME``: one run (or resume) in this process."""
    store, sleep_s, executor, workers, resume = args
    try:
        _run(store, float(sleep_s), executor, int(workers), resume == "1")
    except optimizers.store.StoreBusyError as exc:
        print(f"BUSY {exc}", file=sys.stderr)
        return 3
    return 0


def _spawn(store, sleep_s, executor="serial", workers=1, resume=False):
    cmd = [sys.executable, __file__, "--child", str(store), str(sleep_s), executor, str(workers),
           "1" if resume else "0"]
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.Popen(cmd, env=env, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)


def _count(path) -> int:
    try:
        db = sqlite3.connect(f"file:{path}?mode=ro", uri=True, timeout=5)
        try:
            return db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0]
        finally:
            db.close()
    except sqlite3.DatabaseError:
        return 0


def _wait(proc, path, n, timeout=120) -> None:
    deadline = time.monotonic() + timeout
    while _count(path) < n:
        if proc.poll() is not None or time.monotonic() > deadline:
            raise RuntimeError(f"the run ended or stalled before {n} evaluations: {proc.communicate()[1][-500:]}")
        time.sleep(0.002)


def _children(pid) -> list[int]:
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                if int((entry / "stat").read_text().rsplit(")", 1)[1].split()[1]) == pid:
                    out.append(int(entry.name))
            except (OSError, IndexError):
                pass
    return out


def _alive(pid) -> bool:
    try:
        return Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0] != "Z"
    except OSError:
        return False


def _survivors(pids, seconds) -> list[int]:
    deadline = time.monotonic() + seconds
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.02)
    return [p for p in pids if _alive(p)]


def _resume(path):
    """Resume in this process (serially); return the result, the number of evaluations it ran and the number
    the warnings say were lost (``None``: no warning; ``-1``: a warning without a number)."""
    problem = SleepyQuadratic()
    with warnings.catch_warnings(record=True) as caught:
        warnings.simplefilter("always")
        result = optimizers.resume(path, problem, progress=False)
    ran = getattr(problem, "calls", 0)
    reports = [str(w.message) for w in caught if issubclass(w.category, StoreRecoveryWarning)]
    if not reports:
        return result, ran, None
    m = re.search(r"(\d+) of the \d+ evaluations the run committed are lost", reports[0])
    return result, ran, int(m[1]) if m else -1


def _told(path) -> int:
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    try:
        row = db.execute("SELECT n_told FROM checkpoints").fetchone()
    finally:
        db.close()
    return 0 if row is None else row[0]


class Attempt:
    def __init__(self, reference):
        self.reference = reference
        self.problems: list[str] = []
        self.lost = 0
        self.refused = 0  # concurrent resumes refused as "another process is writing"

    def check(self, ok: bool, what: str) -> None:
        if not ok:
            self.problems.append(what)

    def same_run(self, result, path) -> None:
        drop = list(TIMING_COLUMNS)
        self.check(result.history.drop(columns=drop).equals(self.reference.history.drop(columns=drop)),
                   "history differs from the uninterrupted run")
        with RunStore.open(path) as store:
            evals = store.evaluations()
            self.check(sorted(evals) == list(range(BUDGET)), "evaluations missing or stored twice")
            self.check(store.meta["status"] == "complete", f"status {store.meta['status']!r} after the resume")


def attempt(scenario: str, rng, work: Path, reference, sleep_s: float) -> Attempt:
    a = Attempt(reference)
    path = work / "store.sqlite"
    parallel = scenario in ("sigterm", "sigkill-workers")
    proc = _spawn(path, sleep_s * (4 if parallel else 1), *(("processes", 2) if parallel else ("serial", 1)))
    _wait(proc, path, int(rng.integers(1, BUDGET - 4)))
    workers = _children(proc.pid) if parallel else []
    proc.send_signal(signal.SIGTERM if scenario == "sigterm" else signal.SIGKILL)
    _, stderr = proc.communicate(timeout=60)
    committed = _count(path)  # read-only: the log stays as the kill left it
    told = _told(path)  # evaluations told by the killed run (its last checkpoint)
    if parallel:
        a.check(_survivors(workers, 10 if scenario == "sigterm" else 5) == [], "a worker process survived")
    if scenario == "sigterm":
        a.check(proc.returncode != 0, "exit status 0 after SIGTERM")
        with RunStore.open(path) as store:
            a.check(store.meta["status"] == "interrupted", f"status {store.meta['status']!r} after SIGTERM")

    target = path
    if scenario == "main-file-only":
        (work / "copy").mkdir()
        target = work / "copy" / "store.sqlite"
        shutil.copy(path, target)
    elif scenario == "torn-wal":
        wal = Path(str(path) + "-wal")
        size = wal.stat().st_size
        if size > 32:
            with open(wal, "r+b") as f:
                f.truncate(int(rng.integers(32, size)))

    if scenario == "concurrent-resume":
        procs = [_spawn(path, 0.0, resume=True) for _ in range(2)]
        outs = [p.communicate(timeout=120) for p in procs]
        codes = sorted(p.returncode for p in procs)
        a.check(codes in ([0, 0], [0, 3]), f"exit statuses {codes}: {[o[1][-300:] for o in outs]}")
        for p, (_, err) in zip(procs, outs):
            if p.returncode == 3:
                a.refused += 1
                a.check("another process is writing run store" in err, f"loser said: {err[-200:]}")
        result, ran, reported = _resume(path)  # the complete run, read back
        ran = None
    else:
        result, ran, reported = _resume(target)
    with RunStore.open(target) as store:
        recorded = store.meta.get("recoveries", [])
    if ran is not None:  # what the store held when resumed: the rest was evaluated (serially, here)
        remaining = BUDGET - ran
    if scenario in ("sigkill", "sigterm", "sigkill-workers", "concurrent-resume"):
        a.check(reported is None, "a loss was reported for an intact log")
        a.check(ran is None or remaining == committed, "evaluations lost from an intact log")
    elif scenario == "main-file-only":
        a.lost = committed - remaining
        a.check(remaining >= told, "told evaluations lost")
        a.check(a.lost == 0 or reported is not None, f"{a.lost} evaluations lost without a word")
    elif scenario == "torn-wal":
        a.lost = committed - remaining
        a.check(remaining >= told, "told evaluations lost")
        a.check(reported == (a.lost or None), f"{a.lost} evaluations lost, {reported} reported")
        a.check(bool(recorded) == bool(a.lost), "the report was not recorded in the store")
    a.same_run(result, target)
    return a


SCENARIOS = ("sigkill", "main-file-only", "torn-wal", "concurrent-resume", "sigterm", "sigkill-workers")


def main(argv=None) -> int:
    if argv is None and len(sys.argv) > 1 and sys.argv[1] == "--child":
        return _child(sys.argv[2:])
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--attempts", type=int, default=10, help="attempts per scenario (default 10)")
    ap.add_argument("--quick", action="store_true", help="1 attempt per scenario (a smoke test)")
    ap.add_argument("--seed", type=int, default=0, help="seed of the kill points and truncation offsets")
    ap.add_argument("--sleep", type=float, default=0.01, help="seconds per evaluation of the stand-in (default 0.01)")
    ap.add_argument("--scenario", action="append", choices=SCENARIOS, help="only these (repeatable)")
    args = ap.parse_args(argv)
    attempts = 1 if args.quick else args.attempts
    rng = np.random.default_rng(args.seed)
    reference = _run(None, 0.0)
    rows = []
    with tempfile.TemporaryDirectory() as tmp:
        for scenario in args.scenario or SCENARIOS:
            failures, lost, refused, notes = 0, 0, 0, []
            for i in range(attempts):
                work = Path(tmp) / f"{scenario}-{i}"
                work.mkdir()
                a = attempt(scenario, rng, work, reference, args.sleep)
                failures += bool(a.problems)
                lost += a.lost
                refused += a.refused
                notes += a.problems
            if scenario == "concurrent-resume":
                notes.insert(0, f"(the second resume was refused in {refused} of {attempts})")
            rows.append((scenario, attempts, failures, lost, "; ".join(dict.fromkeys(notes))))
    print(f"{'scenario':<20} {'attempts':>8} {'failures':>8} {'evaluations lost':>17}  notes")
    for scenario, n, failures, lost, notes in rows:
        print(f"{scenario:<20} {n:>8} {failures:>8} {lost:>17}  {notes}")
    print("evaluations lost: committed evaluations of the generation in flight that the damage removed; each was "
          "reported and evaluated again on resume")
    return 1 if any(r[2] for r in rows) else 0


if __name__ == "__main__":
    sys.exit(main())
