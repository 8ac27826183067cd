"""minimize(): the result and its history, callbacks and early stopping, progress bar, argument errors."""

from __future__ import annotations

import numpy as np
import pytest

import optimizers
from optimizers import ElementwiseProblem, Evaluation, QuadraticProblem, SubspaceProblem

SCENARIOS = ("flat", "uphill", "downhill")
TERMS = ("f_E", "f_d", "f_r", "f_tau", "fitness", "distance_m", "energy_J", "duration_s", "falls", "torque_Nm")


class ManyObjectives(ElementwiseProblem):
    """Thirty objectives named like the hexapod's (``"flat.f_E"``, …), all functions of ``x``."""

    def __init__(self):
        self.base = QuadraticProblem(3)
        self.space = self.base.space

    def evaluate(self, x):
        f = self.base.evaluate(x).fitness
        objectives = {f"{s}.{t}": float(f * (i + 1) + j) for i, s in enumerate(SCENARIOS) for j, t in enumerate(TERMS)}
        return Evaluation(f, objectives, ("fall",) if x[0] > 0.9 else ())


def test_history_has_every_objective_and_the_flags():
    result = optimizers.minimize(ManyObjectives(), 25, optimizer="random", options={"popsize": 5}, progress=False)
    history = result.history
    keys = [f"{s}.{t}" for s in SCENARIOS for t in TERMS]
    assert list(history.columns) == ["generation", "x0", "x1", "x2", *keys, "fitness", "flags", "wall_time_s",
                                     "eval_time_s"]
    assert np.allclose(history["uphill.f_r"], 2 * history["fitness"] + 2)
    assert ((history["x0"] > 0.9) == history["flags"].map(lambda f: "fall" in f)).all()
    assert history["wall_time_s"].is_monotonic_increasing and (history["eval_time_s"] > 0).all()  # serial


def test_fixed_parameters_of_a_subspace_problem_appear_in_the_result():
    base = QuadraticProblem(4, x0=np.ones(4))
    problem = SubspaceProblem(base, ["x1", "x3"], fixed={"x0": 0.1, "x2": 0.2})
    result = optimizers.minimize(problem, 12, optimizer="pso", options={"popsize": 4}, progress=False)
    assert set(result.best_parameters) == {"x0", "x1", "x2", "x3"}
    assert (result.best_parameters["x0"], result.best_parameters["x2"]) == (0.1, 0.2)
    assert (result.history["x0"] == 0.1).all() and (result.history["x2"] == 0.2).all()
    assert np.array_equal(result.best_x, [result.best_parameters["x1"], result.best_parameters["x3"]])
    assert result.best_fitness == base.evaluate(problem.full_vector(result.best_x)).fitness


def test_callback_sees_every_generation_and_can_stop_the_run(tmp_path):
    seen = []

    def callback(info):
        seen.append(info)
        return info.generation == 2

    problem = QuadraticProblem(3, x0=np.ones(3))
    result = optimizers.minimize(problem, 50, optimizer="pso", options={"popsize": 6}, callback=callback,
                                 store=tmp_path / "run.db", progress=False)
    assert [i.generation for i in seen] == [0, 1, 2]
    assert [i.n_evaluations for i in seen] == [6, 12, 18] and all(i.budget == 50 for i in seen)
    assert result.stopped_early and result.n_evaluations == len(result.history) == 18
    full = optimizers.minimize(problem, 50, optimizer="pso", options={"popsize": 6}, progress=False)
    assert np.array_equal(seen[1].fitnesses, full.history["fitness"].to_numpy()[6:12])
    assert seen[2].best_fitness == full.history["fitness"][:18].min()
    assert isinstance(seen[0].optimizer, optimizers.PSO)
    with optimizers.RunStore.open(tmp_path / "run.db") as store:
        assert store.meta["status"] == "stopped"
    resumed = optimizers.resume(tmp_path / "run.db", problem, progress=False)  # a stopped run can be continued
    assert resumed.n_evaluations == 50 and not resumed.stopped_early
    assert resumed.history["fitness"].equals(full.history["fitness"])


def test_last_generation_is_truncated_to_the_budget():
    result = optimizers.minimize(QuadraticProblem(3), 14, optimizer="pso", options={"popsize": 6}, progress=False)
    assert result.history.groupby("generation").size().tolist() == [6, 6, 2] and result.n_generations == 3


def test_progress_bar_shows_evaluations_and_best(capsys):
    optimizers.minimize(QuadraticProblem(3), 12, optimizer="random", options={"popsize": 4}, progress=True)
    err = capsys.readouterr().err
    assert "12/12" in err and "best=" in err and "eval" in err
    optimizers.minimize(QuadraticProblem(3), 12, optimizer="random", options={"popsize": 4}, progress=False)
    assert capsys.readouterr().err == ""


def test_resume_true_without_a_store_file_starts_the_run(tmp_path):
    problem = QuadraticProblem(3)
    fresh = optimizers.minimize(problem, 10, optimizer="ga", options={"popsize": 4}, store=tmp_path / "new.db",
                                resume=True, progress=False)
    assert fresh.n_evaluations == 10 and (tmp_path / "new.db").exists()


def test_bad_optimizer_argument():
    with pytest.raises(ValueError, match="optimizer must be a registered name"):
        optimizers.minimize(QuadraticProblem(3), 5, optimizer=42, progress=False)
    with pytest.raises(ValueError, match="unknown optimiser 'nope'"):
        optimizers.minimize(QuadraticProblem(3), 5, optimizer="nope", progress=False)


@pytest.mark.parametrize("argument, value, valid", [
    ("seed", 1.5, r"\[0, 4294967295\]"), ("seed", True, r"\[0, 4294967295\]"), ("seed", "3", r"\[0, 4294967295\]"),
    ("seed", -1, r"\[0, 4294967295\]"), ("seed", 2**32, r"\[0, 4294967295\]"),
    ("budget", 10.0, r"\[1, inf\)"), ("budget", False, r"\[1, inf\)"), ("budget", "10", r"\[1, inf\)"),
])
def test_integer_arguments_are_refused_not_rounded(argument, value, valid):
    kwargs = {"budget": 10, "seed": 0, argument: value}
    with pytest.raises(ValueError, match=rf"^{argument} must be an integer in {valid}, got "):
        optimizers.minimize(QuadraticProblem(3), kwargs.pop("budget"), optimizer="random", progress=False, **kwargs)


def test_numpy_integers_are_integers():
    a = optimizers.minimize(QuadraticProblem(3), np.int64(10), optimizer="random", seed=np.uint32(4),
                            n_workers=np.int8(1), progress=False)
    b = optimizers.minimize(QuadraticProblem(3), 10, optimizer="random", seed=4, progress=False)
    assert a.seed == 4 and a.budget == 10 and a.history["fitness"].equals(b.history["fitness"])


def test_an_optimizer_that_stops_ends_the_run_and_its_report_is_the_result_s_extra():
    from optimizers import Optimizer

    class TwoGenerations(Optimizer):
        name = "two-generations"

        def _setup(self):
            self.rng = np.random.default_rng(self.seed)

        def _ask(self):
            return self.rng.uniform(size=(3, self.space.dim))

        def _tell(self, units, fitnesses):
            pass

        def stop(self):
            return self.n_told >= 6

        def report(self):
            return {"told": self.n_told}

    result = optimizers.minimize(QuadraticProblem(2), 30, optimizer=TwoGenerations, progress=False)
    assert result.n_evaluations == 6 and result.stopped_early and result.extra == {"told": 6}
    plain = optimizers.minimize(QuadraticProblem(2), 6, optimizer="random", options={"popsize": 3}, progress=False)
    assert plain.extra == {} and not plain.stopped_early  # the defaults: never stop, report nothing


def test_the_progress_bar_estimates_from_the_average_rate_when_a_batch_completes_at_once(monkeypatch):
    """A generation evaluated as one batch completes 40 evaluations at one moment: the time left is the budget's
    rest at the run's average rate (here 40 in 10 s: 80 more take 20 s), not the first evaluation's time."""
    import tqdm as tqdm_module

    from optimizers.minimize import _Run

    run = _Run(QuadraticProblem(2), optimizers.create("random", QuadraticProblem(2).space, 0, budget=120), "x", 120,
               None, False)
    now = [0.0]
    bar = run.progress_bar(True)
    bar._time = lambda: now[0]
    bar.start_t = bar.last_print_t = 0.0
    now[0] = 10.0
    for _ in range(40):
        bar.update(1)
    meter = tqdm_module.tqdm.format_meter(**bar.format_dict)
    bar.close()
    assert "40/120" in meter and "00:10<00:20" in meter, meter
