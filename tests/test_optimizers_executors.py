"""Backends: identical results on every executor; worker deaths and evaluation errors never stop a run."""

from __future__ import annotations

import concurrent.futures as cf
import logging
import re

import numpy as np
import pytest

import optimizers
from optimizers import PENALTY_FITNESS, TIMING_COLUMNS, QuadraticProblem, RunStore
from optimizers.executors import make_backend

from helpers import CountingProblem, FailingProblem, KillingProblem

PROBLEM = QuadraticProblem(4, x0=np.ones(4))
RUN = {"optimizer": "pso", "options": {"popsize": 6}, "seed": 2, "progress": False}
BUDGET = 20


@pytest.fixture(scope="module")
def dask_client():
    distributed = pytest.importorskip("distributed")
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, host="127.0.0.1",
                                       dashboard_address=":0", silence_logs=logging.ERROR)
    client = distributed.Client(cluster)
    yield client
    client.close()
    cluster.close()


def _reproducible(result):
    return result.history.drop(columns=list(TIMING_COLUMNS))


@pytest.fixture(scope="module")
def serial():
    return optimizers.minimize(PROBLEM, BUDGET, **RUN)


def test_two_processes_give_the_serial_history(serial):
    parallel = optimizers.minimize(PROBLEM, BUDGET, executor="processes", n_workers=2, **RUN)
    assert _reproducible(parallel).equals(_reproducible(serial))


@pytest.mark.slow  # Dask
def test_dask_local_cluster_gives_the_serial_history(serial):
    on_dask = optimizers.minimize(PROBLEM, BUDGET, executor="dask-local", n_workers=2, **RUN)
    assert _reproducible(on_dask).equals(_reproducible(serial))


@pytest.mark.slow  # Dask
def test_a_scheduler_address_a_user_client_and_a_user_executor_give_the_serial_history(serial, dask_client):
    address = "dask://" + dask_client.scheduler.address.removeprefix("tcp://")
    assert _reproducible(optimizers.minimize(PROBLEM, BUDGET, executor=address, **RUN)).equals(_reproducible(serial))
    on_client = optimizers.minimize(PROBLEM, BUDGET, executor=dask_client, **RUN)
    assert _reproducible(on_client).equals(_reproducible(serial))
    with cf.ThreadPoolExecutor(3) as pool:
        assert _reproducible(optimizers.minimize(PROBLEM, BUDGET, executor=pool, **RUN)).equals(_reproducible(serial))
    assert dask_client.status == "running"  # a user's client is not closed


@pytest.mark.parametrize("executor", ["processes", pytest.param("client", marks=pytest.mark.slow)])
def test_each_worker_keeps_one_copy_of_the_problem(executor, dask_client):
    result = optimizers.minimize(CountingProblem(4), 12, optimizer="random", options={"popsize": 6},
                                 executor=dask_client if executor == "client" else executor, n_workers=2,
                                 progress=False)
    calls = result.history["calls_of_this_copy"]
    assert calls.max() >= 6 and sorted(calls.value_counts().index.astype(int))[:2] == [1, 2]


def _random_points(budget=BUDGET):
    """The points random search asks with seed 2 (they do not depend on the fitnesses)."""
    return optimizers.minimize(PROBLEM, budget, optimizer="random", options={"popsize": 6}, seed=2, progress=False)


def _killer_threshold(reference, n_killers):
    return np.sort(reference.history["x0"].to_numpy())[-n_killers]


def test_a_worker_killed_once_is_replaced_and_the_evaluation_retried(tmp_path):
    reference = _random_points()
    problem = KillingProblem(PROBLEM, _killer_threshold(reference, 1), once_dir=str(tmp_path))
    result = optimizers.minimize(problem, BUDGET, optimizer="random", options={"popsize": 6}, seed=2,
                                 executor="processes", n_workers=2, store=tmp_path / "run.db", progress=False)
    assert _reproducible(result).equals(_reproducible(reference))  # nothing lost, nothing penalised
    with RunStore.open(tmp_path / "run.db") as store:
        evals = store.evaluations()
    killer = int(reference.history["x0"].idxmax())
    assert evals[killer].attempts == 2 and evals[killer].flags == ()
    assert len(list(tmp_path.glob("[0-9a-f]" * 40))) == 1  # the marker: it really did kill its worker


@pytest.mark.parametrize("executor", ["processes", pytest.param("dask-local", marks=pytest.mark.slow)])
def test_a_point_that_always_kills_its_worker_is_penalised_and_the_run_goes_on(executor):
    reference = _random_points()
    threshold = _killer_threshold(reference, 1)
    result = optimizers.minimize(KillingProblem(PROBLEM, threshold), BUDGET, optimizer="random",
                                 options={"popsize": 6}, seed=2, executor=executor, n_workers=2, progress=False)
    history, expected = result.history, reference.history
    killed = history["x0"] >= threshold
    assert killed.sum() == 1 and result.n_evaluations == BUDGET
    assert (history.loc[killed, "fitness"] == PENALTY_FITNESS).all()
    assert history.loc[killed, "flags"].tolist() == [("worker_failed",)]
    assert history.loc[~killed, "fitness"].equals(expected.loc[~killed, "fitness"])
    assert (history.loc[~killed, "flags"] == ()).all()


@pytest.mark.parametrize("executor, n_workers", [("serial", 1), ("processes", 2)])
def test_an_exception_in_evaluate_is_recorded_not_raised(tmp_path, executor, n_workers):
    reference = _random_points()
    threshold = _killer_threshold(reference, 3)
    result = optimizers.minimize(FailingProblem(PROBLEM, threshold), BUDGET, optimizer="random",
                                 options={"popsize": 6}, seed=2, executor=executor, n_workers=n_workers,
                                 store=tmp_path / "run.db", progress=False)
    failed = result.history["x0"] >= threshold
    assert failed.sum() == 3
    assert (result.history.loc[failed, "fitness"] == PENALTY_FITNESS).all()
    assert set(result.history.loc[failed, "flags"]) == {("evaluation_error",)}
    assert result.history.loc[failed, "quadratic_part"].isna().all()
    with RunStore.open(tmp_path / "run.db") as store:
        errors = [r.error for r in store.evaluations().values() if r.error]
    assert len(errors) == 3 and all("ValueError: deliberate failure" in e for e in errors)


def test_executor_arguments_are_validated():
    with pytest.raises(ValueError, match=r"n_workers must be an integer in \[1, inf\), got 0"):
        make_backend(None, 0, PROBLEM)
    with pytest.raises(ValueError, match="n_workers must be 1"):
        make_backend("serial", 2, PROBLEM)
    with pytest.raises(ValueError, match="executor must be None, 'serial', 'processes'"):
        make_backend("threads", 1, PROBLEM)

    class Local(QuadraticProblem):
        pass

    unpicklable = Local(2)
    unpicklable.hook = lambda: None
    with pytest.raises(ValueError, match="cannot be pickled"):
        make_backend("processes", 2, unpicklable)


def test_a_worker_death_in_a_user_executor_is_a_clear_error():
    import multiprocessing

    threshold = _killer_threshold(_random_points(), 1)
    with cf.ProcessPoolExecutor(2, mp_context=multiprocessing.get_context("spawn")) as pool:
        with pytest.raises(RuntimeError, match="cannot be replaced; use executor='processes'"):
            optimizers.minimize(KillingProblem(PROBLEM, threshold), BUDGET, optimizer="random",
                                options={"popsize": 6}, seed=2, executor=pool, progress=False)


@pytest.mark.slow  # real simulations on processes and Dask
def test_the_real_simulation_gives_the_same_bits_on_every_executor():
    """Determinism: same morphology and scenario, same fitness bit for bit, serially, on processes, on Dask and
    batched on two threads."""
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings

    problem = HexapodProblem(["uphill30"], EvaluationSettings(measured_cycles=1),
                             parameters=["body_height", "foot_damping", "outer_femur_length"])
    run = {"optimizer": "random", "options": {"popsize": 4}, "seed": 3, "progress": False}
    histories = [optimizers.minimize(problem, 4, executor=ex, n_workers=n, **run).history
                 for ex, n in (("serial", 1), ("processes", 2), ("dask-local", 2), ("batched", 2))]
    bits = [[f.hex() for f in h["fitness"]] for h in histories]
    assert bits[0] == bits[1] == bits[2] == bits[3]  # batched x2: two threads, each stepping a chunk of its own
    assert _reproducible_frame(histories[0]).equals(_reproducible_frame(histories[2]))


def _reproducible_frame(history):
    return history.drop(columns=list(TIMING_COLUMNS))


def test_the_dask_executors_name_their_extra_when_dask_is_missing(monkeypatch):
    import sys

    monkeypatch.setitem(sys.modules, "distributed", None)  # as if dask[distributed] were not installed
    for executor in ("dask-local", "tcp://127.0.0.1:8786"):
        with pytest.raises(ValueError, match=rf"executor '{executor}' needs distributed, which is not installed: "
                                             r"pip install 'hexapod-gym\[dask\]'"):
            make_backend(executor, 2, PROBLEM)


def test_the_address_dask_scheduler_prints_is_accepted():
    from optimizers.executors import check_executor

    check_executor("tcp://10.0.0.5:8786", 1)
    check_executor("dask://10.0.0.5:8786", 1)
    with pytest.raises(ValueError, match=r"expected dask://HOST:PORT or tcp://HOST:PORT"):
        check_executor("tcp://10.0.0.5", 1)


def test_more_workers_than_cores_warn_with_the_core_count():
    from optimizers.executors import _cores

    with pytest.warns(UserWarning, match=rf"n_workers={_cores() + 1} is more than this machine's {_cores()} cores"):
        backend = make_backend("processes", _cores() + 1, PROBLEM)  # no process starts before a submit
    backend.close()


@pytest.mark.parametrize("value", [1.5, 2.0, True, "2", None])
def test_n_workers_follows_the_integer_rule(value):
    with pytest.raises(ValueError, match=rf"n_workers must be an integer in \[1, inf\), got {re.escape(repr(value))}"):
        optimizers.minimize(PROBLEM, 4, n_workers=value, **RUN)



def test_the_dask_client_s_lines_about_a_lost_scheduler_are_dropped_and_nothing_else():
    """The run reports a lost scheduler once, in one line; the client's own "gave up reconnecting" line (read
    from distributed's source, so a change of its wording fails here) and its reconnect tracebacks are
    dropped, and every other record passes."""
    import inspect

    distributed = pytest.importorskip("distributed")
    from optimizers.executors import _QuietLostScheduler

    logged = re.findall(r'logger\.error\(\s*"([^"]+)"', inspect.getsource(distributed.Client._reconnect))
    assert logged and logged[0].startswith(_QuietLostScheduler.GAVE_UP), logged

    def record(msg, args=(), exc_info=None):
        return logging.LogRecord("distributed.client", logging.ERROR, __file__, 0, msg, args, exc_info)

    quiet = _QuietLostScheduler()
    assert not quiet.filter(record(logged[0], (10.0,)))
    assert not quiet.filter(record("reconnect failed", exc_info=(OSError, OSError("refused"), None)))
    assert quiet.filter(record("Failed to serialize %s", ("x",)))
    assert quiet.filter(record("an evaluation failed", exc_info=(ValueError, ValueError("bad"), None)))
