"""Our problems driven by Optuna, ioh and pymoo; Optuna's samplers as our plugins.

Each adapter runs a small real optimisation through the foreign library and is checked for the budget, for
the best value against our own evaluation of the returned point, and for determinism under a seed.
"""

from __future__ import annotations

import json
import math
import pickle
import sys

import numpy as np
import optuna
import pytest

import optimizers
from optimizers import ElementwiseProblem, Evaluation, ParameterSpace, QuadraticProblem, minimize
from optimizers.optuna_plugin import OptunaOptimizer

optuna.logging.set_verbosity(optuna.logging.WARNING)
pytestmark = pytest.mark.filterwarnings("ignore::optuna.exceptions.ExperimentalWarning")

QUAD = QuadraticProblem(4, lower=[0.0, 0.0, -1.0, 0.0], upper=[1.0, 2.0, 1.0, 1.0])


class TwoObjectives(ElementwiseProblem):
    """A cheap stand-in with two conflicting objectives (distance to two points), for the multi-objective path."""

    def __init__(self):
        self.space = ParameterSpace(("a", "b"), np.zeros(2), np.ones(2), np.zeros(2))

    def evaluate(self, x):
        x = np.asarray(x, float)
        f1, f2 = float(np.sum((x - 0.2) ** 2)), float(np.sum((x - 0.8) ** 2))
        return Evaluation(f1 + f2, {"near": f1, "far": f2})


@pytest.fixture(scope="module")
def hexapod():
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings

    return HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1))


def _same(a, b) -> bool:
    cols = [c for c in a.history.columns if c not in optimizers.TIMING_COLUMNS]
    return a.history[cols].equals(b.history[cols])


# ------------------------------------------------------------------------------------ optuna:<Sampler>
@pytest.mark.parametrize("sampler, options", [("TPESampler", {"popsize": 5}), ("CmaEsSampler", {}),
                                              ("NSGAIISampler", {"popsize": 6}), ("QMCSampler", {"popsize": 5}),
                                              ("RandomSampler", {})])
def test_optuna_samplers_run_within_budget_deterministically_and_resume(sampler, options, tmp_path):
    name = f"optuna:{sampler}"
    kw = dict(optimizer=name, options=options, seed=3, progress=False)
    a = minimize(QUAD, 23, **kw)  # 23 is no multiple of any batch size: a partial last batch
    assert a.n_evaluations == len(a.history) == 23
    assert a.best_fitness == QUAD.evaluate(a.best_x).fitness == a.history.fitness.min()
    b = minimize(QUAD, 23, **kw)
    assert _same(a, b)
    store = tmp_path / "run.sqlite"
    stopped = minimize(QUAD, 23, **kw, store=store, callback=lambda info: info.generation == 1)
    assert stopped.stopped_early and stopped.n_evaluations < 23
    resumed = minimize(QUAD, 23, **kw, store=store, resume=True)  # restored from the pickled checkpoint
    assert _same(a, resumed)
    opt = optimizers.create(name, QUAD.space, 3, budget=23, **options)
    assert type(opt).deterministic and pickle.loads(pickle.dumps(opt.state_dict()))


def test_optuna_sampler_gives_the_same_history_in_another_process():
    import os
    import subprocess

    code = ("import warnings; warnings.filterwarnings('ignore'); from optimizers import minimize, QuadraticProblem; "
            "q = QuadraticProblem(4, lower=[0.0, 0.0, -1.0, 0.0], upper=[1.0, 2.0, 1.0, 1.0]); "
            "r = minimize(q, 23, optimizer='optuna:TPESampler', options={'popsize': 5}, seed=3, progress=False); "
            "print(r.history['fitness'].to_numpy().tobytes().hex())")
    env = {**os.environ, "PYTHONHASHSEED": "12345"}  # another hash seed: set and dict orders must not matter
    done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, env=env, timeout=120)
    assert done.returncode == 0, done.stderr[-2000:]
    here = minimize(QUAD, 23, optimizer="optuna:TPESampler", options={"popsize": 5}, seed=3, progress=False)
    assert done.stdout.strip() == here.history["fitness"].to_numpy().tobytes().hex()


def test_optuna_batch_size_and_options_pass_through():
    cma = optimizers.create("optuna:CmaEsSampler", QUAD.space, 0)
    assert cma.popsize == 4 + math.floor(3 * math.log(4)) and len(cma.ask()) == cma.popsize
    cma = optimizers.create("optuna:CmaEsSampler", QUAD.space, 0, popsize=9, n_startup_trials=2)
    assert len(cma.ask()) == 9 and cma.study.sampler._popsize == 9 and cma.study.sampler._n_startup_trials == 2
    tpe = optimizers.create("optuna:TPESampler", QUAD.space, 0, n_startup_trials=3, multivariate=True)
    assert tpe.study.sampler._n_startup_trials == 3 and len(tpe.ask()) == 8
    nsga = optimizers.create("optuna:NSGAIISampler", QUAD.space, 0)
    assert nsga.popsize == 50 == nsga.study.sampler._population_size
    from hexapod_gym.app.cli import build_parser
    from hexapod_gym.app.runs import RunConfig, resolve_config

    args = build_parser().parse_args(["optimize", "--optimizer", "optuna:TPESampler", "--population", "6"])
    # the CLI's --population reaches the plugin
    assert resolve_config(RunConfig.from_args(args))["options"] == {"popsize": 6}


def test_optuna_bad_options_are_one_line_errors():
    with pytest.raises(ValueError, match=r"unknown option\(s\) 'n_startup'; valid: popsize, .*n_startup_trials") as e:
        optimizers.create("optuna:TPESampler", QUAD.space, n_startup=3)
    assert "\n" not in str(e.value)
    with pytest.raises(ValueError, match="'seed' is set from the run's seed"):
        OptunaOptimizer.configure(sampler="RandomSampler", seed=2)
    with pytest.raises(ValueError, match="unknown sampler 'Nope'; valid: .*TPESampler"):
        optimizers.registry.factory("optuna:Nope")
    with pytest.raises(ValueError, match="popsize"):
        optimizers.create("optuna:TPESampler", QUAD.space, popsize=0)
    with pytest.raises(ValueError, match="GridSampler is not supported: it stops the study"):
        optimizers.registry.factory("optuna:GridSampler")


def test_missing_optuna_names_the_extra(monkeypatch):
    monkeypatch.setitem(sys.modules, "optuna", None)  # import optuna → ImportError
    with pytest.raises(ValueError, match=r"pip install 'hexapod-gym\[optuna\]'") as e:
        minimize(QUAD, 4, optimizer="optuna:TPESampler", progress=False)
    assert isinstance(e.value, ImportError)


def test_optuna_plugin_on_the_hexapod(hexapod):
    kw = dict(optimizer="optuna:TPESampler", options={"popsize": 2}, seed=5, progress=False)
    a = minimize(hexapod, 4, **kw)
    assert a.n_evaluations == 4 and a.n_generations == 2
    assert a.best_fitness == hexapod.evaluate(a.best_x).fitness
    assert _same(a, minimize(hexapod, 4, **kw))


# ------------------------------------------------------------------------------------ OptunaProblem
def test_optunahub_style_problem_in_study_optimize():
    from optimizers.integrations.optuna import OptunaProblem

    problem = OptunaProblem(QUAD)
    space = problem.search_space
    assert list(space) == list(QUAD.space.names)
    assert [(d.low, d.high) for d in space.values()] == list(zip(QUAD.space.lower, QUAD.space.upper))
    assert problem.directions == [optuna.study.StudyDirection.MINIMIZE]

    def run():
        study = optuna.create_study(directions=problem.directions, sampler=optuna.samplers.TPESampler(seed=0))
        study.optimize(problem, n_trials=15)
        return study

    a, b = run(), run()
    assert len(a.trials) == 15
    x = QUAD.space.vector(a.best_params)
    assert a.best_value == QUAD.evaluate(x).fitness == problem.evaluate(a.best_params)
    assert a.best_trial.user_attrs["quadratic_part"] == QUAD.evaluate(x).objectives["quadratic_part"]
    assert [t.values for t in a.trials] == [t.values for t in b.trials]


def test_optunahub_style_problem_multi_objective():
    from optimizers.integrations.optuna import OptunaProblem

    base = TwoObjectives()
    problem = OptunaProblem(base, objectives=("near", "far"))
    assert len(problem.directions) == 2
    study = optuna.create_study(directions=problem.directions, sampler=optuna.samplers.NSGAIISampler(seed=0))
    study.optimize(problem, n_trials=12)
    assert len(study.trials) == 12 and study.best_trials
    for t in study.best_trials:
        ev = base.evaluate(base.space.vector(t.params))
        assert t.values == [ev.objectives["near"], ev.objectives["far"]]
    with pytest.raises(ValueError, match="'energy' not in the evaluation"):
        OptunaProblem(base, objectives=("energy",)).evaluate({"a": 0.5, "b": 0.5})


# ------------------------------------------------------------------------------------ ioh
def test_ioh_problem_logs_a_run_of_our_plugin_and_of_a_foreign_loop(tmp_path):
    import ioh

    from optimizers.integrations.ioh import IOHProblem, read_analyzer_data

    adapter = IOHProblem(QUAD)
    f = adapter.ioh
    assert f.meta_data.n_variables == 4
    assert np.array_equal(f.bounds.lb, QUAD.space.lower) and np.array_equal(f.bounds.ub, QUAD.space.upper)
    assert f.optimum.y == QUAD.offset and np.array_equal(f.optimum.x, QUAD.optimum)
    logger = ioh.logger.Analyzer(root=str(tmp_path), folder_name="runs", algorithm_name="pso")
    adapter.attach_logger(logger)
    results = [adapter.run("pso", 37, options={"popsize": 8}, seed=s) for s in (0, 0, 1)]
    rng = np.random.default_rng(0)  # an ioh-style optimiser: calls f(x) itself
    for _ in range(12):
        f(QUAD.space.from_unit(rng.random(4)))
    f.reset()
    logger.close()
    (x0, y0), (x1, y1), _ = results
    assert y0 == QUAD.evaluate(x0).fitness and np.array_equal(x0, x1) and y0 == y1
    index = json.loads(next(tmp_path.rglob("*.json")).read_text())
    runs = index["scenarios"][0]["runs"]
    assert [r["evals"] for r in runs] == [37, 37, 37, 12]
    assert runs[0]["best"]["y"] == y0 and runs[0]["best"]["x"] == list(x0)
    data = read_analyzer_data(tmp_path)  # IOHanalyzer's rules hold for ioh's own output
    assert data.groupby("run").evaluations.max().tolist()[:3] == [37, 37, 37]
    assert data[data.run == 1].raw_y.tolist() == data[data.run == 2].raw_y.tolist()


def test_ioh_optimum_placeholders(hexapod):
    from optimizers.integrations.ioh import IOHProblem, optimum_placeholder

    x, y = optimum_placeholder(hexapod)
    assert y == 0.0 and np.isnan(x).all() and len(x) == 19
    assert IOHProblem(hexapod).ioh.optimum.y == 0.0
    assert optimum_placeholder(TwoObjectives())[1] == -math.inf
    with pytest.raises(ValueError, match="optimum x must have 4 values"):
        IOHProblem(QUAD, optimum=([0.0], 1.0))


def test_read_analyzer_data_rejects_broken_files(tmp_path):
    from optimizers.integrations.ioh import read_analyzer_data

    index = {"version": "0.3.2", "function_id": 1, "function_name": "f", "maximization": False,
             "algorithm": {"name": "a", "info": ""}, "attributes": ["evaluations", "raw_y"],
             "scenarios": [{"dimension": 2, "path": "f.dat",
                            "runs": [{"instance": 1, "evals": 5, "best": {"y": 1.0}}]}]}
    (tmp_path / "f.dat").write_text("evaluations raw_y\n1 2.0\n3 1.0\n")
    (tmp_path / "i.json").write_text(json.dumps(index))
    with pytest.raises(ValueError, match="version 0.3.2 < 0.3.3"):
        read_analyzer_data(tmp_path)
    index["version"] = "0.4.2"
    (tmp_path / "i.json").write_text(json.dumps(index))
    assert read_analyzer_data(tmp_path).raw_y.tolist() == [2.0, 1.0]
    (tmp_path / "f.dat").write_text('"evaluations" "raw_y"\n1 2.0\n3 1.0\n')  # the old export's quoted header
    with pytest.raises(ValueError, match="does not name the index's attributes"):
        read_analyzer_data(tmp_path)


# ------------------------------------------------------------------------------------ pymoo
@pytest.mark.parametrize("algorithm", ["GA", "DE"])
def test_pymoo_algorithms_drive_our_problem(algorithm):
    from pymoo.algorithms.soo.nonconvex.de import DE
    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.optimize import minimize as pymoo_minimize

    from optimizers.integrations.pymoo import PymooProblem

    def run():
        with PymooProblem(QUAD) as problem:
            res = pymoo_minimize(problem, {"GA": GA, "DE": DE}[algorithm](pop_size=10), ("n_eval", 40), seed=1)
        return problem, res

    (p1, r1), (_, r2) = run(), run()
    assert p1.evaluations == len(p1.history) == 40
    assert r1.F[0] == QUAD.evaluate(r1.X).fitness == min(ev.fitness for _, ev in p1.history)
    assert np.array_equal(r1.X, r2.X) and np.array_equal(r1.F, r2.F)


def test_pymoo_population_on_worker_processes_gives_the_serial_result():
    from pymoo.algorithms.soo.nonconvex.pso import PSO
    from pymoo.optimize import minimize as pymoo_minimize

    from optimizers.integrations.pymoo import PymooProblem

    results = []
    for executor, workers in (("serial", 1), ("processes", 2)):
        with PymooProblem(QUAD, executor=executor, n_workers=workers) as problem:
            results.append(pymoo_minimize(problem, PSO(pop_size=8), ("n_eval", 24), seed=2))
        assert problem.evaluations == 24 and problem._backend is None
    assert np.array_equal(results[0].X, results[1].X) and results[0].F[0] == QUAD.evaluate(results[1].X).fitness


def test_pymoo_multi_objective():
    from pymoo.algorithms.moo.nsga2 import NSGA2
    from pymoo.optimize import minimize as pymoo_minimize

    from optimizers.integrations.pymoo import PymooProblem

    base = TwoObjectives()
    with PymooProblem(base, objectives=("near", "far")) as problem:
        res = pymoo_minimize(problem, NSGA2(pop_size=8), ("n_eval", 24), seed=0)
    assert problem.n_obj == 2 and res.F.shape[1] == 2 and problem.evaluations == 24
    ev = base.evaluate(res.X[0])
    assert list(res.F[0]) == [ev.objectives["near"], ev.objectives["far"]]
