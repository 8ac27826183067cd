"""Synchronising a test with a run in a subprocess on an event, not on time.

The child calls :func:`stop_after_stored` before it starts its run: once the run store has committed the n-th
evaluation, the child prints :data:`MARKER` on its stdout and blocks (in ``time.sleep``, which SIGINT and SIGTERM
interrupt and SIGKILL ends).  The test reads the child's stdout with :func:`wait_for_stop` and signals it then:
exactly n evaluations are stored, however loaded the machine, and the run cannot finish before the signal.
"""

from __future__ import annotations

import os
import selectors
import subprocess
import time

MARKER = "stop-point reached"


def stop_after_stored(n: int) -> None:
    """In the child: block the run right after its store commits the ``n``-th evaluation (of this process)."""
    from optimizers.store import RunStore

    write = RunStore.write_evaluation
    stored = [0]

    def write_then_stop(self, record):
        write(self, record)
        stored[0] += 1
        if stored[0] == n:
            os.write(1, f"{MARKER} {n}\n".encode())
            while True:
                time.sleep(3600)

    RunStore.write_evaluation = write_then_stop


def child_code(n: int, tests_dir: str, body: str) -> str:
    """``python -c`` source: the tests directory on the path, the stop point armed at ``n``, then ``body``."""
    return (f"import sys; sys.path.insert(0, {tests_dir!r})\n"
            f"import stop_points; stop_points.stop_after_stored({n})\n" + body)


def wait_for_stop(proc: subprocess.Popen, timeout_s: float = 300.0) -> None:
    """In the test: return when the child (started with ``stdout=PIPE``) reached its stop point; fail if it ended
    first or did not get there within ``timeout_s`` (a generous bound for a stalled machine, not a sync)."""
    deadline = time.monotonic() + timeout_s
    sel = selectors.DefaultSelector()
    sel.register(proc.stdout, selectors.EVENT_READ)
    seen = b""
    try:
        while MARKER.encode() not in seen:
            left = deadline - time.monotonic()
            assert left > 0, f"the child never reached its stop point; its output: {seen!r}"
            if sel.select(left):
                chunk = os.read(proc.stdout.fileno(), 4096)
                if not chunk:
                    proc.wait()
                    raise AssertionError(f"the child ended (code {proc.returncode}) before its stop point; "
                                         f"stdout {seen!r}, stderr {proc.stderr.read() if proc.stderr else ''!r}")
                seen += chunk
    finally:
        sel.close()
