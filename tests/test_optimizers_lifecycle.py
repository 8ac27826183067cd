"""Worker processes from start to end: a script that cannot start its workers stops with one error, the
warm-up is kept out of the evaluation times, SIGTERM is handled like Ctrl-C, and no worker outlives a
killed parent."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import textwrap
import time
from pathlib import Path

import numpy as np
import pytest

import optimizers
from optimizers import TIMING_COLUMNS, QuadraticProblem, RunStore
from optimizers.executors import WorkersFailedError

from helpers import FailingProblem, SlowQuadratic, WarmingProblem, calls
from stop_points import wait_for_stop

TESTS = Path(__file__).resolve().parent
ROOT = TESTS.parent


def _env() -> dict:
    return {**os.environ, "PYTHONPATH": os.pathsep.join([str(ROOT), str(TESTS)])}


def test_a_quick_start_script_without_the_main_guard_stops_at_once_with_the_spawn_idiom(tmp_path):
    script = tmp_path / "quick_start.py"
    # the README's quick start, on the cheap stand-in problem (what fails is the script, not the physics)
    script.write_text(textwrap.dedent("""
        from optimizers import QuadraticProblem, minimize

        result = minimize(QuadraticProblem(4), budget=8, optimizer="cmaes", n_workers=2, executor="processes",
                          seed=1, progress=False)
        print("RESULT", result.best_fitness)
    """))
    start = time.monotonic()
    proc = subprocess.run([sys.executable, str(script)], cwd=tmp_path, env=_env(), capture_output=True, text=True,
                          timeout=240)
    elapsed = time.monotonic() - start
    assert proc.returncode != 0 and "RESULT" not in proc.stdout
    last = proc.stderr.strip().splitlines()[-1]
    assert last.startswith("optimizers.executors.WorkersFailedError: the worker processes died before they could start")
    assert 'guard it with `if __name__ == "__main__":`' in last
    assert elapsed < 120, elapsed  # no retries, no penalised history: one round of worker start-ups


def test_a_session_whose_first_evaluations_all_fail_raises_and_stores_nothing(tmp_path):
    path = tmp_path / "run.db"
    problem = FailingProblem(QuadraticProblem(4), fail_from=-1.0)  # every point fails
    with pytest.raises(WorkersFailedError, match=r"every worker failed its first evaluation \(2 of 2 with 1 "
                                                 r"worker\(s\): evaluation_error\): ValueError: deliberate failure"):
        optimizers.minimize(problem, 12, optimizer="random", options={"popsize": 6}, store=path, progress=False)
    with RunStore.open(path) as store:
        assert store.count() == 0 and store.meta["status"] == "failed"


def test_one_failing_first_evaluation_is_recorded_and_the_run_goes_on():
    reference = optimizers.minimize(QuadraticProblem(4), 12, optimizer="random", options={"popsize": 6}, seed=2,
                                    progress=False)
    first = reference.history.loc[0, "x0"]

    class FailsFirst(QuadraticProblem):
        def evaluate(self, x):
            if x[0] == first:
                raise ValueError("only this point fails")
            return super().evaluate(x)

    result = optimizers.minimize(FailsFirst(4), 12, optimizer="random", options={"popsize": 6}, seed=2, progress=False)
    assert result.history.loc[0, "flags"] == ("evaluation_error",) and result.n_evaluations == 12
    assert (result.history.loc[1:, "flags"] == ()).all()


@pytest.mark.parametrize("executor, n_workers", [("serial", 1), ("processes", 2)])
def test_the_warm_up_runs_once_per_worker_and_is_not_counted_as_evaluation_time(tmp_path, executor, n_workers):
    log = tmp_path / "warm.txt"
    result = optimizers.minimize(WarmingProblem(log_path=str(log)), 12, optimizer="random", options={"popsize": 6},
                                 executor=executor, n_workers=n_workers, progress=False)
    pids = calls(log)
    assert len(pids) == len(set(pids)) == n_workers  # once in each worker process, never again
    assert (str(os.getpid()) in pids) == (executor == "serial")
    assert result.history["eval_time_s"].max() < 0.3  # each evaluation takes microseconds, the warm-up 0.3 s


def test_a_failing_warm_up_is_each_evaluation_s_error():
    class BadWarmUp(QuadraticProblem):
        def warm_up(self):
            raise OSError("no model here")

    with pytest.raises(WorkersFailedError, match="every worker failed its first evaluation.*OSError: no model here"):
        optimizers.minimize(BadWarmUp(3), 6, optimizer="random", options={"popsize": 3}, progress=False)


# ------------------------------------------------------------------------------------ signals and orphans
def _start_run(path, budget, stop_after, sleep_s=0.05):
    """A run on two worker processes in a child that blocks once ``stop_after`` evaluations are stored
    (stop_points.py); :func:`stop_points.wait_for_stop` returns when it is there."""
    code = textwrap.dedent(f"""
        import numpy as np, optimizers
        from helpers import SlowQuadratic
        if __name__ == "__main__":
            import stop_points
            stop_points.stop_after_stored({stop_after})
            optimizers.minimize(SlowQuadratic(4, sleep_s={sleep_s}, x0=np.ones(4)), {budget}, optimizer="pso",
                                options={{"popsize": 8}}, seed=3, executor="processes", n_workers=2,
                                store={str(path)!r}, progress=False)
    """)
    script = Path(path).with_suffix(".py")
    script.write_text(code)
    return subprocess.Popen([sys.executable, str(script)], env=_env(), stdout=subprocess.PIPE,
                            stderr=subprocess.PIPE, text=True)


def _children(pid) -> list[int]:
    """Process ids whose parent is ``pid`` (from /proc)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            try:
                fields = (entry / "stat").read_text().rsplit(")", 1)[1].split()
            except OSError:
                continue
            if int(fields[1]) == pid:
                out.append(int(entry.name))
    return out


def _alive(pid) -> bool:
    try:
        state = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()[0]
    except OSError:
        return False
    return state != "Z"  # an orphan's zombie waiting for init is not running


def _wait_until_gone(pids, seconds) -> list[int]:
    deadline = time.monotonic() + seconds
    while any(_alive(p) for p in pids) and time.monotonic() < deadline:
        time.sleep(0.05)
    return [p for p in pids if _alive(p)]


pytestmark_linux = pytest.mark.skipif(not Path("/proc/self/stat").exists(), reason="reads /proc")


@pytestmark_linux
def test_sigterm_ends_the_workers_marks_the_store_interrupted_and_the_run_resumes_exactly(tmp_path):
    path, budget = tmp_path / "run.db", 40
    proc = _start_run(path, budget, stop_after=10)
    wait_for_stop(proc)
    children = _children(proc.pid)
    assert len(children) >= 2  # the two workers (and multiprocessing's resource tracker)
    proc.send_signal(signal.SIGTERM)
    _, stderr = proc.communicate(timeout=60)
    assert proc.returncode != 0 and "optimizers.minimize.Terminated: SIGTERM" in stderr
    assert _wait_until_gone(children, 10) == []
    with RunStore.open(path) as store:
        assert store.meta["status"] == "interrupted"
        done = store.count()
    log = tmp_path / "calls.txt"
    resumed = optimizers.resume(path, SlowQuadratic(4, x0=np.ones(4), log_path=str(log)), progress=False)
    reference = optimizers.minimize(SlowQuadratic(4, x0=np.ones(4)), budget, optimizer="pso", options={"popsize": 8},
                                    seed=3, progress=False)
    assert len(calls(log)) == budget - done
    timing = list(TIMING_COLUMNS)
    assert resumed.history.drop(columns=timing).equals(reference.history.drop(columns=timing))


@pytestmark_linux
def test_the_workers_of_a_killed_parent_exit_within_seconds(tmp_path):
    path = tmp_path / "run.db"
    proc = _start_run(path, 400, stop_after=4, sleep_s=0.2)
    wait_for_stop(proc)
    children = _children(proc.pid)
    assert len(children) >= 2
    proc.kill()
    proc.communicate(timeout=30)
    assert _wait_until_gone(children, 5) == []
