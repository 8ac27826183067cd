"""Attacks with bad input: numbers, adapters' points, and the user errors that used to end in a traceback.

One rule for numbers: ASCII decimal literals on the command line; :func:`hexapod_gym._validate.integer` and
``real`` (and the optimiser package's ``as_integer``, the same rule) in the API.  Adapters check a point's
type, shape, finiteness and box before they evaluate it.  Every user error is one line: exit status 2 on the
command line, a ``ValueError``/``TypeError`` naming the argument in the API.
"""

from __future__ import annotations

import http.server
import json
import threading

import numpy as np
import pytest

import optimizers
from hexapod_gym import EvaluationSettings, Morphology
from hexapod_gym._validate import integer, parse_integer, parse_real, real
from hexapod_gym.app.cli import main
from optimizers import QuadraticProblem
from optimizers.base import as_integer
from optimizers.problem import Evaluation


def _one_line_error(argv, capsys, *words) -> str:
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    for word in words:
        assert word in err, err
    return err


# ---------------------------------------------------------------------------------------------- numbers
@pytest.mark.parametrize("argv, words", [
    (["evaluate", "--set", "body_height=٠.١"], ("--set body_height", "is not a number")),   # Arabic-Indic digits
    (["evaluate", "--set", "body_height=０.１"], ("--set body_height", "is not a number")),  # full-width digits
    (["evaluate", "--cycles", "١"], ("argument --cycles: must be an integer",)),
    (["evaluate", "--cycles", "１"], ("argument --cycles: must be an integer",)),
    (["optimize", "--budget", "١٢"], ("argument --budget: must be an integer",)),
    (["optimize", "--seed", "٣"], ("argument --seed: must be an integer",)),
    (["render", "--out", "x.png", "--at", "nan"], ("argument --at: must be a decimal number written in ASCII",)),
    (["render", "--out", "x.png", "--at", "١"], ("argument --at: must be a decimal number written in ASCII",)),
    (["render", "--out", "x.gif", "--fps", "1_0"], ("argument --fps: must be an integer",)),
    (["evaluate", "--scenario", "slope_deg=٣٠"], ("slope_deg",)),
    (["evaluate", "--scenario", "slope_deg=0,weight=0"], ("give at least one scenario a weight > 0",)),
])
def test_the_command_line_reads_ascii_decimal_literals_only(argv, words, capsys):
    _one_line_error(argv, capsys, *words)


def test_the_parsers_take_ascii_literals_and_nothing_else():
    assert parse_integer("n", "-12") == -12 and parse_real("v", "1e-3") == 0.001 and parse_real("v", ".5") == 0.5
    for text in ("١", "１", "1_0", " 1", "1 ", "+", "", "0x10", "1e", "٠.١", "½"):
        with pytest.raises(ValueError, match="v: .* is not a number"):
            parse_real("v", text)
    for text in ("inf", "-Infinity", "nan", "1e999"):
        with pytest.raises(ValueError, match="v: .* is not finite"):
            parse_real("v", text)
    for text in ("١٢", "1_0", "1.0", "1e3", " 3"):
        with pytest.raises(ValueError, match="ASCII"):
            parse_integer("n", text)


_TABLE = [1, np.int64(3), np.int8(-2), True, np.bool_(False), 2.0, np.float32(2.0), "2", None, 1.5, [1]]


def test_the_simulation_and_the_optimisers_apply_the_same_integer_rule():
    """The two packages cannot import each other: the rule is kept in each, and this table keeps them equal."""
    for value in _TABLE:
        outcomes = []
        for rule in (integer, as_integer):
            try:
                outcomes.append(rule("n", value, 0))
            except ValueError:
                outcomes.append("refused")
        assert outcomes[0] == outcomes[1], value
    assert [integer("n", v) for v in (1, np.int64(3))] == [1, 3]


def test_the_real_rule():
    assert real("v", np.float32(0.5)) == 0.5 and type(real("v", np.float32(0.5))) is float
    for bad in (True, "1", None, float("nan"), float("inf"), 1j, [1.0]):
        with pytest.raises(ValueError, match="^v must be a finite number"):
            real("v", bad)
    with pytest.raises(ValueError, match=r"v must be a finite number in \(0, 10\] s, got 11.0"):
        real("v", 11, 0, 10, low_open=True, unit="s")


@pytest.mark.parametrize("kwargs, words", [
    ({"weights": {}}, "at least one objective a weight > 0"),
    ({"weights": {"energy": 0, "rotation": 0.0}}, "at least one objective a weight > 0"),
    ({"cycle_period_s": 1e5}, "cycle_period_s must be a finite number in (0, 10] s"),
    ({"cycle_period_s": 1100}, "cycle_period_s must be a finite number in (0, 10] s"),
    ({"cycle_period_s": True}, "cycle_period_s must be a finite number"),
    ({"fall_penalty": "10"}, "fall_penalty must be a finite number in (0, inf)"),
    ({"fall_penalty": float("nan")}, "fall_penalty must be a finite number"),
])
def test_evaluation_settings_refuse_what_would_evaluate_nonsense(kwargs, words):
    with pytest.raises(ValueError) as info:
        EvaluationSettings(**kwargs)
    assert words in str(info.value) and "\n" not in str(info.value)


def test_numpy_scalars_are_accepted_as_python_numbers():
    s = EvaluationSettings(fall_penalty=np.float32(5), cycle_period_s=np.float64(1.1))
    assert type(s.fall_penalty) is float and type(s.cycle_period_s) is float and s.fall_penalty == 5.0


def test_the_env_applies_the_rule_to_its_arguments():
    from hexapod_gym.envs import SzabadkaEnv

    with pytest.raises(ValueError, match="action_scale must be a finite number in \\(0, inf\\) rad, got bool True"):
        SzabadkaEnv(action_scale=True)
    with pytest.raises(ValueError, match="reset_noise_scale must be a finite number in \\[0, 0.5\\) rad"):
        SzabadkaEnv(reset_noise_scale=0.5)
    env = SzabadkaEnv(action_scale=np.float32(0.25), measured_cycles=1)
    try:
        assert env.action_scale == 0.25 and type(env.action_scale) is float
        with pytest.raises(TypeError, match="options must be a dict"):
            env.reset(options=["morphology"])
    finally:
        env.close()


@pytest.mark.parametrize("kwargs, error, words", [
    ({"progress": "no"}, ValueError, "progress must be True or False"),
    ({"n_workers": 0}, ValueError, "n_workers must be an integer in [1, inf)"),
    ({"n_workers": 2.0}, ValueError, "n_workers must be an integer in [1, inf)"),
    ({"options": {"seed": 1}}, ValueError, "seed given in options"),
    ({"options": ["popsize"]}, TypeError, "options must be a mapping"),
])
def test_minimize_refuses_bad_arguments_before_anything_runs(kwargs, error, words, tmp_path):
    with pytest.raises(error) as info:
        optimizers.minimize(QuadraticProblem(3), 4, optimizer="random", store=tmp_path / "run.db", **kwargs)
    assert words in str(info.value)
    assert list(tmp_path.iterdir()) == []


def test_validate_takes_n_workers_by_the_same_rule():
    from hexapod_gym.validation import validate

    with pytest.raises(ValueError, match=r"n_workers must be an integer in \[1, inf\), got float 2.0"):
        validate(Morphology(), n_workers=2.0)


def test_a_morphology_from_a_mapping_names_a_bad_base():
    with pytest.raises(TypeError, match="base must be a Morphology or None"):
        Morphology.from_mapping({}, base="initial")
    with pytest.raises(TypeError, match="values must be a mapping"):
        Morphology.from_mapping([("body_height", 0.1)])


# ---------------------------------------------------------------------------------------------- adapters
_BAD_POINTS = [
    (np.array([0.5, 0.5, 2.0]), ValueError, r"x\[2\] \(x2\) = 2.0 is outside the box \[0.0, 1.0\]"),
    (np.array([0.5, 0.5]), ValueError, r"x must be a sequence of 3 real numbers .*shape \(2,\)"),
    (np.array([0.5, np.nan, 0.5]), ValueError, r"x\[1\] \(x1\) must be finite, got nan"),
    ("0.5", TypeError, "x must be a sequence of 3 real numbers"),
    (["0.5", "0.5", "0.5"], TypeError, "x must be a sequence of 3 real numbers"),
    ([True, False, True], TypeError, "x must be a sequence of 3 real numbers"),
]


@pytest.mark.parametrize("x, error, words", _BAD_POINTS)
def test_the_ioh_adapter_checks_a_point_before_it_evaluates(x, error, words):
    pytest.importorskip("ioh")
    from optimizers.integrations.ioh import IOHProblem

    adapter = IOHProblem(QuadraticProblem(3))
    with pytest.raises(error, match=words):
        adapter(x)
    assert adapter(np.array([0.3, 0.3, 0.3])) == pytest.approx(1.0)


@pytest.mark.parametrize("x, error, words", _BAD_POINTS)
def test_the_pymoo_adapter_checks_a_population_before_it_evaluates(x, error, words):
    pytest.importorskip("pymoo")
    from optimizers.integrations.pymoo import PymooProblem

    if isinstance(x, str):
        words = "X must be a population of points"
    elif words.startswith("x"):
        words = "X\\[0\\]" + words[1:]
    with PymooProblem(QuadraticProblem(3)) as problem:
        with pytest.raises(error, match=words):
            problem.evaluate(x if isinstance(x, str) else [x])
        assert problem.evaluations == 0


@pytest.mark.parametrize("kwargs, words", [
    ({"executor": "bogus"}, "executor"),
    ({"n_workers": 0}, "n_workers must be an integer in [1, inf)"),
    ({"n_workers": 2.0}, "n_workers must be an integer in [1, inf)"),
])
def test_the_pymoo_adapter_refuses_a_bad_executor_at_once(kwargs, words):
    pytest.importorskip("pymoo")
    from optimizers.integrations.pymoo import PymooProblem

    with pytest.raises(ValueError) as info:
        PymooProblem(QuadraticProblem(3), **kwargs)
    assert words in str(info.value)


@pytest.mark.parametrize("params, error, words", [
    ({"x0": 0.5, "x1": 0.5, "x2": 1.5}, ValueError, r"params\[2\] \(x2\) = 1.5 is outside the box"),
    ({"x0": 0.5, "x1": 0.5}, ValueError, "params: missing parameter"),
    ({"x0": 0.5, "x1": 0.5, "x2": 0.5, "x9": 0}, ValueError, "params: unknown parameter"),
    ({"x0": "0.5", "x1": 0.5, "x2": 0.5}, TypeError, "params must be a sequence of 3 real numbers"),
    ({"x0": float("nan"), "x1": 0.5, "x2": 0.5}, ValueError, r"params\[0\] \(x0\) must be finite"),
    ([0.5, 0.5, 0.5], TypeError, "params must be a mapping"),
])
def test_the_optuna_adapter_checks_a_point_before_it_evaluates(params, error, words):
    pytest.importorskip("optuna")
    from optimizers.integrations.optuna import OptunaProblem

    with pytest.raises(error, match=words):
        OptunaProblem(QuadraticProblem(3)).evaluate(params)


@pytest.mark.parametrize("sampler, options, words", [
    ("optuna:TPESampler", {"seed": 1}, "seed given in options"),
    ("optuna:CmaEsSampler", {"x0": {"x0": 2.0}}, "option 'x0' value of 'x0' must be a number in [0, 1]"),
    ("optuna:CmaEsSampler", {"x0": {"bogus": 0.5}}, "option 'x0' names unknown parameter(s) 'bogus'"),
    ("optuna:CmaEsSampler", {"x0": [0.5]}, "option 'x0' must map parameter names"),
    ("optuna:TPESampler", {"n_startup_trials": "a"}, "option 'n_startup_trials' must be a number"),
    ("optuna:TPESampler", {"bogus": 1}, "unknown option(s) 'bogus'"),
])
def test_optuna_sampler_options_are_refused_in_one_line(sampler, options, words):
    pytest.importorskip("optuna")
    with pytest.raises(ValueError) as info:
        optimizers.minimize(QuadraticProblem(3), 8, optimizer=sampler, options=options, progress=False)
    assert words in str(info.value) and "\n" not in str(info.value)


# ---------------------------------------------------------------------------------------------- tracebacks
class _SometimesAString(QuadraticProblem):
    """A user's problem whose objective is ``bad`` (a string, a dict) for some points (``None``: never)."""

    def __init__(self, bad=None):
        super().__init__(3)
        self.bad = bad

    def evaluate(self, x):
        ev = super().evaluate(x)
        if self.bad is not None and x[0] > 0.5:
            return Evaluation(ev.fitness, {"quadratic_part": self.bad})
        return ev

    def describe(self):
        return {**super().describe(), "class": "QuadraticProblem"}


@pytest.mark.parametrize("bad, words", [("large", "= 'large' (str)"), ({"a": 1}, "= {'a': 1} (dict)")])
def test_a_string_objective_is_refused_before_it_is_stored_and_the_store_stays_resumable(bad, words, tmp_path):
    path = tmp_path / "run.db"
    with pytest.raises(ValueError) as info:
        optimizers.minimize(_SometimesAString(bad), 16, optimizer="random", options={"popsize": 4}, seed=1,
                            store=path, progress=False)
    assert f"returned objective 'quadratic_part' {words}" in str(info.value)
    result = optimizers.resume(path, _SometimesAString(), progress=False)
    reference = optimizers.minimize(_SometimesAString(), 16, optimizer="random", options={"popsize": 4}, seed=1,
                                    progress=False)
    assert result.n_evaluations == 16 and np.array_equal(result.history["fitness"], reference.history["fitness"])


def test_an_http_server_at_the_executor_address_is_not_a_dask_scheduler(monkeypatch):
    pytest.importorskip("distributed")
    import optimizers.executors

    monkeypatch.setattr(optimizers.executors, "_HANDSHAKE_TIMEOUT_S", 1.0)  # a scheduler greets in milliseconds
    server = http.server.ThreadingHTTPServer(("127.0.0.1", 0), http.server.BaseHTTPRequestHandler)
    thread = threading.Thread(target=server.serve_forever, daemon=True)
    thread.start()
    try:
        address = f"127.0.0.1:{server.server_address[1]}"
        with pytest.raises(ConnectionError) as info:
            optimizers.minimize(QuadraticProblem(3), 4, optimizer="random", executor=f"dask://{address}",
                                progress=False)
        message = str(info.value)
        assert f"no Dask scheduler answers at tcp://{address}" in message and "\n" not in message
    finally:
        server.shutdown()
        server.server_close()


def test_pareto_resume_of_an_optimize_run_or_a_config_without_objectives_is_one_line(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    config = {"optimizer": "pso", "options": {}, "budget": 4, "seed": 0, "workers": 1, "executor": "serial",
              "scenarios": ["flat"], "measured_cycles": 1}
    (run / "config.json").write_text(json.dumps(config))
    (run / "store.sqlite").write_bytes(b"")
    before = (run / "config.json").read_bytes()
    _one_line_error(["pareto", "--resume", str(run)], capsys, "names no 'objectives'", "is not a pareto run",
                    f"hexapod-gym optimize --resume {run}")
    (run / "config.json").write_text(json.dumps({**config, "objectives": ["energy"]}))
    _one_line_error(["pareto", "--resume", str(run)], capsys, "'objectives' must list two or more distinct names")
    (run / "config.json").write_bytes(before)
    assert sorted(p.name for p in run.iterdir()) == ["config.json", "store.sqlite"]


@pytest.mark.parametrize("argv, words", [
    (["optimize", "--population", "100000000"], ("argument --population: must be an integer in [2, 120000]",)),
    (["optimize", "--inner", "nsga2"], ("--inner nsga2 is a multi-objective optimiser",)),
    (["optimize", "--optimizer", "nsga2"], ("multi-objective optimiser", "hexapod-gym pareto --optimizer nsga2")),
])
def test_optimize_refuses_before_a_run_directory_or_a_simulation(argv, words, tmp_path, capsys):
    run = tmp_path / "run"
    err = _one_line_error([*argv, "--out", str(run), "--quiet", "--no-figures"], capsys, *words)
    assert "run directory:" not in err and not run.exists()


def test_a_failed_pareto_start_leaves_nothing(tmp_path, capsys, monkeypatch):
    import hexapod_gym.app.runs as runs  # the run-directory flow pareto shares with optimize

    minimize = runs.minimize  # the store is created, then the backend refuses
    monkeypatch.setattr(runs, "minimize", lambda *a, **k: minimize(*a, **{**k, "executor": object()}))
    run = tmp_path / "run"
    argv = ["pareto", "--budget", "4", "--population", "4", "--scenario", "flat", "--cycles", "1", "--executor",
            "serial", "--quiet", "--no-figures", "--out", str(run)]
    assert main(argv) == 2
    said, error = capsys.readouterr().err.splitlines()  # where the run was going to be, then the one-line error
    assert said.startswith("run directory:") and "executor must be" in error and "Traceback" not in error
    assert not run.exists()
    monkeypatch.setattr(runs, "minimize", minimize)
    _one_line_error([*argv, "--objective", "energy"], capsys, "--objective")  # and the same command says so
    assert not run.exists()


def test_the_throughput_benchmarks_refuse_a_budget_inside_one_generation():
    import importlib.util
    from pathlib import Path

    spec = importlib.util.spec_from_file_location(
        "optimizer_throughput", Path(__file__).resolve().parents[1] / "benchmarks" / "optimizer_throughput.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    with pytest.raises(ValueError, match="8 evaluations are less than two generations of popsize 16"):
        module.throughput(QuadraticProblem(3), 8, "serial", 1)
    rates = module.throughput(QuadraticProblem(3), 8, "serial", 1, popsize=4)
    assert rates["steady"] > 0


@pytest.mark.slow
def test_a_dask_scheduler_that_dies_mid_run_is_one_line_and_the_run_resumes(tmp_path):
    """A scheduler and a worker in their own processes; the scheduler is killed while the run waits for its
    evaluations: one line (exit status 2 on the command line), no traceback logged, and the store resumes."""
    import os
    import signal
    import socket
    import subprocess
    import sys
    import textwrap
    import time
    from pathlib import Path

    pytest.importorskip("distributed")
    tests = Path(__file__).resolve().parent
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(tests.parent), str(tests)])}
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    scheduler = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_scheduler", "--host", "127.0.0.1",
                                  "--port", str(port), "--dashboard-address", ":0"],
                                 stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    worker = subprocess.Popen([sys.executable, "-m", "distributed.cli.dask_worker", f"tcp://127.0.0.1:{port}",
                               "--nworkers", "1", "--nthreads", "1"],
                              stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
    path = tmp_path / "run.db"
    code = textwrap.dedent(f"""
        import sys, optimizers
        from optimizers.executors import SchedulerLostError
        from test_optimizers_problems import SlowQuadratic
        try:
            optimizers.minimize(SlowQuadratic(3, sleep_s=0.2), 400, optimizer="random", options={{"popsize": 4}},
                                executor="dask://127.0.0.1:{port}", store={str(path)!r}, progress=False)
        except SchedulerLostError as exc:
            print(exc, file=sys.stderr)
            sys.exit(2)
    """)
    try:
        time.sleep(3)  # the scheduler and its worker start
        run = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE,
                               text=True, env=env)
        deadline = time.monotonic() + 60
        while time.monotonic() < deadline and run.poll() is None:
            time.sleep(0.5)
            if path.exists() and _stored(path) >= 8:
                break
        scheduler.send_signal(signal.SIGKILL)
        _, err = run.communicate(timeout=120)
    finally:
        for p in (scheduler, worker):
            p.kill()
            p.wait()
    assert run.returncode == 2, err
    assert "Traceback" not in err and err.strip().count("\n") == 0, err
    assert "stopped answering" in err and "resume the run" in err
    result = optimizers.resume(path, optimizers.QuadraticProblem(3), executor="serial", progress=False)
    assert result.n_evaluations == 400


def _stored(path) -> int:
    """Evaluations in the store at ``path`` so far (0 while it is being created)."""
    try:
        with optimizers.RunStore.open(path) as store:
            return store.count()
    except (optimizers.store.StoreError, FileNotFoundError):
        return 0


@pytest.mark.parametrize("seed", [True, 1.5, "1", np.float64(2.0)])
def test_the_vector_env_names_a_seed_of_the_wrong_type(seed):
    from hexapod_gym.envs.vector import SzabadkaVectorEnv

    env = SzabadkaVectorEnv(2, measured_cycles=1)
    try:
        with pytest.raises(TypeError, match="seed must be None, an int or a list of num_envs=2 seeds"):
            env.reset(seed=seed)
    finally:
        env.close()


def test_a_scenario_given_by_name_to_the_simulation_is_a_type_error_naming_it():
    """``simulate_batch`` and ``Simulation`` take ``Scenario`` objects; a name is refused in one line (not an
    AttributeError from deep inside the model builder), and so is a case that is not a pair."""
    from hexapod_gym.batch import simulate_batch
    from hexapod_gym.morphology import Morphology

    with pytest.raises(TypeError, match="scenario must be a hexapod_gym.Scenario, got str 'flat'"):
        simulate_batch([(Morphology(), "flat")])
    with pytest.raises(TypeError, match=r"cases\[0\] must be a \(morphology, scenario\) pair"):
        simulate_batch([Morphology()])
