"""minimize hands the problem whole batches (a generation, or each worker's share): the history is unchanged."""

from __future__ import annotations

import numpy as np
import pytest

import optimizers
from optimizers import TIMING_COLUMNS, ElementwiseProblem, Problem, QuadraticProblem
from optimizers.executors import make_backend

from helpers import KillingProblem

RUN = {"optimizer": "random", "options": {"popsize": 6}, "seed": 2, "progress": False}


class BatchRecordingProblem(Problem):
    """A quadratic evaluated in batches, whose ``evaluate_batch`` reports, per point, the size of its batch and
    the threads given."""

    def __init__(self, dim, **kwargs):
        self.base = QuadraticProblem(dim, **kwargs)
        self.space = self.base.space

    def evaluate_batch(self, points, *, threads=1):
        out = [self.base.evaluate(x) for x in points]
        for e in out:
            e.objectives.update(batch_size=float(len(points)), threads=float(threads))
        return out

    def describe(self):
        return self.base.describe()


class OneByOne(ElementwiseProblem):
    """``base`` seen one point at a time (an ``ElementwiseProblem``: one point after another)."""

    def __init__(self, base: Problem):
        self.base, self.space = base, base.space

    def evaluate(self, x):
        return self.base.evaluate(x)

    def parameters(self, x):
        return self.base.parameters(x)

    def describe(self):
        return self.base.describe()


class BatchKillingProblem(Problem):
    """``KillingProblem`` evaluated in batches (backends hand it batches)."""

    def __init__(self, base: Problem, kill_from: float, once_dir: str | None = None):
        self.killer = KillingProblem(base, kill_from, once_dir)
        self.space = base.space

    def evaluate_batch(self, points, *, threads=1):
        return [self.killer.evaluate(x) for x in points]

    def describe(self):
        return self.killer.describe()


def _bare(history):
    return history.drop(columns=[*TIMING_COLUMNS, "batch_size", "threads"], errors="ignore")


@pytest.mark.parametrize("executor, n_workers, sizes, threads", [
    ("serial", 1, [6] * 18 + [2, 2], 1), ("batched", 2, [6] * 18 + [2, 2], 2),
    ("processes", 2, [3] * 18 + [1, 1], 1)])
def test_each_generation_reaches_the_problem_as_batches_with_the_same_history(executor, n_workers, sizes, threads):
    problem = BatchRecordingProblem(4, x0=np.ones(4))
    reference = optimizers.minimize(OneByOne(problem), 20, **RUN)
    result = optimizers.minimize(problem, 20, executor=executor, n_workers=n_workers, **RUN)
    assert result.history["batch_size"].tolist() == sizes  # generations of 6, the last truncated to 2
    assert (result.history["threads"] == threads).all()
    assert _bare(result.history).equals(_bare(reference.history))


class Doubled(ElementwiseProblem):
    """A point-wise problem: twice the quadratic, one point at a time."""

    def __init__(self, dim):
        self.base = QuadraticProblem(dim)
        self.space = self.base.space

    def evaluate(self, x):
        e = self.base.evaluate(x)
        return type(e)(2 * e.fitness, e.objectives, e.flags)


def test_an_elementwise_problem_is_evaluated_point_by_point():
    assert BatchRecordingProblem(2).evaluates_batches and not QuadraticProblem(2).evaluates_batches
    assert not Doubled(2).evaluates_batches
    result = optimizers.minimize(Doubled(2), 4, executor="batched", n_workers=2, **RUN)
    assert "batch_size" not in result.history
    assert result.history["fitness"].tolist() == [2 * QuadraticProblem(2).evaluate(x).fitness
                                                  for x in result.history[["x0", "x1"]].to_numpy()]
    assert Doubled(2).evaluate_batch([np.zeros(2), np.ones(2)])[1].fitness == Doubled(2).evaluate(np.ones(2)).fitness
    assert BatchRecordingProblem(2).evaluate(np.zeros(2)).objectives["batch_size"] == 1.0  # the batch of one
    assert optimizers.SubspaceProblem(BatchRecordingProblem(2), ["x0"], {"x1": 0.5}).evaluates_batches
    assert not optimizers.SubspaceProblem(QuadraticProblem(2), ["x0"], {"x1": 0.5}).evaluates_batches
    with pytest.raises(TypeError, match="abstract"):
        type("PointOnly", (Problem,), {"evaluate": lambda self, x: None})()  # a Problem defines its batch
    with make_backend("batched", 2, QuadraticProblem(2)) as backend:
        outcomes = list(backend.run_batches([(0, np.zeros(2)), (1, np.ones(2))]))
    assert [o.index for o in outcomes] == [0, 1]


def test_the_batched_hexapod_problem_gives_the_history_of_the_environments_path():
    """Batched on 2 threads, the hexapod problem's history equals the path it replaces (each scenario's
    zero-action env episode, fitness = −return), bit for bit, for the same seed."""
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import RECORDED_OBJECTIVES, EvaluationSettings
    from hexapod_gym.rollout import rollout
    from hexapod_gym.scenarios import GENERIC_ID
    from optimizers import Evaluation

    class EnvPath(HexapodProblem):
        def __init__(self, *a, **kw):  # the env path scores the fitness; the constraint values are the problem's
            super().__init__(*a, **kw)
            self.constraint_names = ()

        def evaluate_batch(self, points, *, threads=1):
            return [self.evaluate(x) for x in points]

        def evaluate(self, x):
            total, objectives, flags = 0.0, {}, []
            for ws in self.scenarios:
                sc = ws.scenario
                ret, info = rollout(GENERIC_ID, self.morphology(x), slope_deg=sc.slope_deg, payload_kg=sc.payload_kg,
                                    friction=sc.friction, gait=sc.gait, settings=self.settings)
                total += ws.weight * -ret
                objectives.update({f"{ws.name}.{k}": float(info["objectives"][k]) for k in RECORDED_OBJECTIVES})
                objectives[f"{ws.name}.fitness"] = -ret
                flags.extend(f"{ws.name}:{f}" for f in info["flags"])
            return Evaluation(total, objectives, tuple(flags))

    args = (["uphill30"], EvaluationSettings(measured_cycles=1))
    run = {"optimizer": "cmaes", "options": {"popsize": 3}, "seed": 4, "progress": False}
    before = optimizers.minimize(EnvPath(*args), 6, **run).history
    batched = optimizers.minimize(HexapodProblem(*args), 6, executor="batched", n_workers=2, **run).history
    assert [f.hex() for f in before["fitness"]] == [f.hex() for f in batched["fitness"]]
    # the constraint values and the simulated cost are the problem's own records, beside what the env path scores
    constraints = [*HexapodProblem(*args).constraint_names, "feasible", "physics_steps"]
    assert (batched["physics_steps"] > 0).all()
    assert _bare(before).equals(_bare(batched).drop(columns=constraints))


def test_a_worker_killed_inside_a_batch_has_the_batch_retried_point_by_point(tmp_path):
    from optimizers import RunStore

    base = QuadraticProblem(4, x0=np.ones(4))
    reference = optimizers.minimize(base, 12, **RUN)
    killer = int(reference.history["x0"].idxmax())
    problem = BatchKillingProblem(base, reference.history["x0"].max(), once_dir=str(tmp_path))
    result = optimizers.minimize(problem, 12, executor="processes", n_workers=2, store=tmp_path / "run.db", **RUN)
    assert _bare(result.history).equals(_bare(reference.history))  # nothing lost, nothing penalised
    with RunStore.open(tmp_path / "run.db") as store:
        retried = sorted(i for i, r in store.evaluations().items() if r.attempts == 2)
    share = [i for i in range(12) if i // 3 == killer // 3]  # the killer's share: 3 of its generation's 6
    assert set(share) <= set(retried) and all(i // 6 == killer // 6 for i in retried)


def test_the_batched_executor_is_validated():
    with pytest.raises(ValueError, match=r"n_workers must be an integer in \[1, inf\), got 0"):
        make_backend("batched", 0, QuadraticProblem(2))
    with make_backend("batched", 3, QuadraticProblem(2)) as backend:
        assert backend.threads == 3
