"""Our :class:`~optimizers.problem.Problem` as an IOHexperimenter (``ioh``) problem, for ioh's loggers.

:class:`IOHProblem` wraps a problem with ``ioh.wrap_problem`` (a real-valued, minimised problem with the
box's bounds and dimension); ``adapter.ioh`` is that ioh problem, a callable ``f(x) -> float`` that any
ioh-style optimiser can drive, and an ``ioh.logger.Analyzer`` attached to it
(:meth:`IOHProblem.attach_logger`) writes IOHanalyzer's data (a ``.json`` index and ``.dat`` files) as
the evaluations happen.  :meth:`IOHProblem.run` runs any of our optimiser plugins through it: each
generation is evaluated on our executors (in parallel) and then passed through the ioh problem in ask
order with its value, so the log is the run's exact sequence of evaluations, evaluated once.
:meth:`IOHProblem.replay` logs a finished run from its history (``Result.history``), the same way.

The optimum placeholder.  ioh wants a problem's optimum ``(x*, y*)``; it uses ``y*`` only to tell
whether the target was hit (``state.final_target_found``) and never writes it to the Analyzer's files.
Our problems' optima are unknown, so ``x*`` is NaN and ``y*`` is, unless ``optimum=`` gives one:

* ``QuadraticProblem``: its true optimum (``problem.optimum``, ``offset``);
* any other problem: its ``fitness_lower_bound`` (``-inf``, ioh's own default for an unknown optimum, unless
  the problem knows a bound: the hexapod problem's is 0.0, which cannot be reached).

Constraints (``constraints=True``, for a problem with ``constraint_names``): each is added to the ioh problem as
an ``ioh.RealConstraint`` named after it, its violation ``max(g, 0)``, enforced ``HIDDEN`` (ioh's: computed for
its loggers, not added to ``y``), so the logged ``y`` stays the fitness.  ioh asks a point's constraints before
its objective; the point is evaluated once, at the first of them.

Snippet (one run of PSO on the cheap stand-in problem, logged for IOHanalyzer)::

    import ioh
    from optimizers import QuadraticProblem
    from optimizers.integrations.ioh import IOHProblem

    adapter = IOHProblem(QuadraticProblem(4))
    logger = ioh.logger.Analyzer(root="ioh_data", folder_name="pso", algorithm_name="pso")
    adapter.attach_logger(logger)
    best_x, best_y = adapter.run("pso", budget=40, options={"popsize": 8}, seed=0)
    logger.close()
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from typing import TYPE_CHECKING, Any

import numpy as np

from ..executors import make_backend
from ..problem import PENALTY_FITNESS, Problem, QuadraticProblem
from ._deps import require
from ._points import check_constraints, check_point

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["IOHProblem", "optimum_placeholder", "read_analyzer_data"]

#: IOHanalyzer reads a ``.json`` index through its JSON path only from this version of the format on
#: (``check_format`` in IOHanalyzer's ``R/readFiles.R``).
_JSON_FORMAT_VERSION = (0, 3, 3)


def _ioh():
    return require("ioh", "ioh", "the ioh adapter")


def optimum_placeholder(problem: Problem) -> tuple[np.ndarray, float]:
    """``(x*, y*)`` given to ioh for ``problem`` (see the module docstring for what it means)."""
    dim = problem.space.dim
    if isinstance(problem, QuadraticProblem):
        return np.asarray(problem.optimum, float).copy(), float(problem.offset)
    return np.full(dim, np.nan), float(getattr(problem, "fitness_lower_bound", -math.inf))


class IOHProblem:
    """``problem`` as an ioh problem (``self.ioh``), named ``name`` (default ``hexapod_gym_<instance id>`` for a
    problem with an ``instance_id``, else ``hexapod_gym_<class>``).

    ``optimum``: ``(x*, y*)`` to give ioh instead of :func:`optimum_placeholder`.  ``instance``: ioh's
    instance id (1), a label in the logs (a hexapod instance's id is its ``name``).  ``constraints``: add the
    problem's constraints to the ioh problem (module docstring).
    """

    def __init__(self, problem: Problem, *, name: str | None = None, instance: int = 1,
                 optimum: tuple[Any, float] | None = None, constraints: bool = False):
        ioh = _ioh()
        self.problem = problem
        space = problem.space
        x_opt, y_opt = optimum_placeholder(problem) if optimum is None else optimum
        x_opt = np.asarray(x_opt, float)
        if x_opt.shape != (space.dim,):
            raise ValueError(f"optimum x must have {space.dim} values, one per parameter, got shape {x_opt.shape}")
        instance_id = getattr(problem, "instance_id", None)  # a benchmark instance's id names it in the logs
        self.name = name or f"hexapod_gym_{instance_id or type(problem).__name__}"
        self._known: dict[bytes, tuple[float, tuple[float, ...]]] = {}
        self.constraints = check_constraints(problem, constraints)
        self.ioh = ioh.wrap_problem(
            self._objective, self.name, ioh.ProblemClass.REAL, dimension=space.dim, instance=int(instance),
            optimization_type=ioh.OptimizationType.MIN, lb=0.0, ub=1.0,
            calculate_objective=lambda _instance, _dim: (x_opt.copy(), float(y_opt)))
        # wrap_problem takes scalar bounds; the box's own bounds are set per component
        self.ioh.bounds.lb = space.lower.copy()
        self.ioh.bounds.ub = space.upper.copy()
        if constraints:
            for j, cname in enumerate(problem.constraint_names):
                self.ioh.add_constraint(ioh.RealConstraint(
                    lambda x, j=j: max(self._outcome(x)[1][j], 0.0), enforced=ioh.ConstraintEnforcement.HIDDEN,
                    name=cname))

    def _outcome(self, x) -> tuple[float, tuple[float, ...]]:
        """``(fitness, constraint values)`` at ``x``: fed or evaluated once, kept until the objective reads it."""
        key = np.asarray(x, float).tobytes()
        if key not in self._known:
            ev = self.problem.evaluate(check_point(self.problem.space, x))
            self._known[key] = (float(ev.fitness), ev.constraints)
        return self._known[key]

    def _objective(self, x) -> float:
        fitness = self._outcome(x)[0]
        del self._known[np.asarray(x, float).tobytes()]
        return fitness

    def __call__(self, x) -> float:
        """The logged fitness at ``x``, checked first (type, shape, finiteness, box: a ``TypeError`` or
        ``ValueError`` naming ``x``; ``self.ioh(x)`` itself answers such a point with NaN)."""
        return self.ioh(check_point(self.problem.space, x))

    def attach_logger(self, logger) -> None:
        """Attach an ioh logger (``ioh.logger.Analyzer(...)``); it sees every later evaluation."""
        self.ioh.attach_logger(logger)

    def feed(self, x, fitness: float, constraints=()) -> float:
        """Pass ``x`` with its known ``fitness`` (and constraint values, with ``constraints=True``) through the ioh
        problem (logged, not evaluated again).  ``x`` is checked for its type, shape and finiteness, not the box: a
        recorded run may have evaluated its start outside it (the initial structure)."""
        x = check_point(self.problem.space, x, box=False)
        constraints = tuple(float(v) for v in constraints)
        if self.constraints and len(constraints) != len(self.problem.constraint_names):
            raise ValueError(f"feed needs {len(self.problem.constraint_names)} constraint values "
                             f"({', '.join(self.problem.constraint_names)}), got {len(constraints)}")
        self._known[x.tobytes()] = (float(fitness), constraints)
        return self.ioh(x)

    def replay(self, history, *, reset: bool = True) -> None:
        """Log a finished run: every row of ``history`` (``Result.history``), in evaluation order."""
        names = list(self.problem.space.names)
        g = (history[list(self.problem.constraint_names)].to_numpy(float) if self.constraints
             else np.empty((len(history), 0)))
        for x, f, c in zip(history[names].to_numpy(float), history["fitness"].to_numpy(float), g):
            self.feed(x, f, c)
        if reset:
            self.ioh.reset()

    def run(self, optimizer="pso", budget: int = 100, *, options: Mapping[str, Any] | None = None, seed: int = 0,
            executor=None, n_workers: int = 1, reset: bool = True) -> tuple[np.ndarray, float]:
        """Run our plugin ``optimizer`` for exactly ``budget`` evaluations, every one logged; ``(best_x, best_y)``.

        A plain ask/tell loop (no run store); ``reset`` ends the ioh run afterwards, so the next call is a
        new run in the logs.
        """
        from ..minimize import build_optimizer

        if isinstance(budget, bool) or not isinstance(budget, (int, np.integer)) or budget < 1:
            raise ValueError(f"budget must be an integer in [1, inf), got {budget!r}")
        _, opt, budget = build_optimizer(self.problem, optimizer, options, seed=seed, budget=int(budget))
        n = 0
        with make_backend(executor, n_workers, self.problem) as backend:
            while n < budget:
                xs = opt.ask()[: budget - n]
                results = {o.index: o.evaluation for o in backend.run(list(enumerate(xs)))}
                fitnesses = [self.feed(x, results[i].fitness, results[i].constraints if self.constraints else ())
                             for i, x in enumerate(xs)]
                told = {}
                if opt.constrained:  # a failed evaluation (no constraint values) is told infeasible
                    m = len(self.problem.constraint_names)
                    told["constraints"] = [results[i].constraints or (PENALTY_FITNESS,) * m for i in range(len(xs))]
                opt.tell(xs, fitnesses, **told)
                n += len(xs)
        best = opt.recommend(), float(opt.best_fitness)
        if reset:
            self.ioh.reset()
        return best


def _version(text: str) -> tuple[int, ...]:
    return tuple(int(p) for p in str(text).split(".") if p.isdigit())


def read_analyzer_data(root) -> pd.DataFrame:
    """Read IOHanalyzer data (``.json`` indices and their ``.dat`` files) under ``root``, checking its rules.

    The rules are those of IOHanalyzer's reader (``read_index_file__json``, ``check_format`` and
    ``read_IOH_v1plus`` in ``R/readFiles.R``): an index has ``version`` ≥ 0.3.3, ``function_id``,
    ``function_name``, ``maximization``, ``algorithm.name``, ``attributes`` (``evaluations`` and ``raw_y``
    among them) and ``scenarios`` (``dimension``, ``path`` of the ``.dat`` file relative to the index,
    ``runs`` with ``instance``, ``evals`` and ``best.y``); a ``.dat`` file is space-separated, each run
    starting with a header line (no digit in its first field) naming the attributes, followed by one
    line per logged evaluation.  Beyond IOHanalyzer's checks: the file holds as many runs as the index
    lists, evaluations rise within a run and end at most at the run's ``evals``, and the index's ``best.y``
    is the best ``raw_y`` of the run (to the ``.dat`` file's 10 significant digits).  A broken rule raises
    ``ValueError`` naming the file.

    Returns one row per logged evaluation: ``algorithm, function_id, function_name, dim, run, instance,
    evaluations, raw_y``.
    """
    import json
    from pathlib import Path

    import pandas as pd

    root = Path(root)
    indices = sorted(root.rglob("*.json"))
    if not indices:
        raise ValueError(f"{root}: no .json index files (IOHanalyzer's format since ioh 0.3.3)")
    rows = []
    for index in indices:
        meta = json.loads(index.read_text())
        missing = [k for k in ("version", "function_id", "function_name", "maximization", "algorithm", "attributes",
                               "scenarios") if k not in meta]
        if missing:
            raise ValueError(f"{index}: missing key(s) {', '.join(missing)}")
        if _version(meta["version"]) < _JSON_FORMAT_VERSION:
            raise ValueError(f"{index}: version {meta['version']} < 0.3.3; IOHanalyzer would not read it as JSON")
        attrs = list(meta["attributes"])
        if not {"evaluations", "raw_y"} <= set(attrs):
            raise ValueError(f"{index}: attributes must include evaluations and raw_y, got {attrs}")
        for scenario in meta["scenarios"]:
            dat = index.parent / scenario["path"]
            if not dat.exists():
                raise ValueError(f"{index}: data file {scenario['path']} does not exist")
            runs: list[list[list[float]]] = []
            for n, line in enumerate(dat.read_text().splitlines(), 1):
                fields = line.split(" ")
                if not any(c.isdigit() for c in fields[0]):
                    if fields[: len(attrs)] != attrs:
                        raise ValueError(f"{dat}:{n}: header {fields} does not name the index's attributes {attrs}")
                    runs.append([])
                elif not runs:
                    raise ValueError(f"{dat}:{n}: data before the first header line")
                else:
                    runs[-1].append([float(v) for v in fields[: len(attrs)]])
            if len(runs) != len(scenario["runs"]):
                raise ValueError(f"{dat}: {len(runs)} runs, the index lists {len(scenario['runs'])}")
            ie, iy = attrs.index("evaluations"), attrs.index("raw_y")
            for k, (lines, run) in enumerate(zip(runs, scenario["runs"])):
                evals = [r[ie] for r in lines]
                ys = [r[iy] for r in lines]
                if not lines or any(b <= a for a, b in zip(evals, evals[1:])) or evals[-1] > run["evals"]:
                    raise ValueError(f"{dat}: run {k + 1}: evaluations must rise and end at most at {run['evals']}")
                best = max(ys) if meta["maximization"] else min(ys)
                if not math.isclose(best, float(run["best"]["y"]), rel_tol=1e-9, abs_tol=1e-12):  # .dat: 10 digits
                    raise ValueError(f"{dat}: run {k + 1}: best raw_y {best} is not the index's best.y "
                                     f"{run['best']['y']}")
                rows += [(meta["algorithm"]["name"], meta["function_id"], meta["function_name"], scenario["dimension"],
                          k + 1, run["instance"], int(e), y) for e, y in zip(evals, ys)]
    return pd.DataFrame(rows, columns=["algorithm", "function_id", "function_name", "dim", "run", "instance",
                                       "evaluations", "raw_y"])
