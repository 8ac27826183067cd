"""Our :class:`~optimizers.problem.Problem` as a pymoo ``Problem``, so any pymoo algorithm can drive it.

:class:`PymooProblem` is vectorised: pymoo hands ``_evaluate`` a whole population ``X`` (``n × d``), and
the adapter evaluates its rows on our executors (``"serial"``, ``"processes"``, ``"dask-local"``, a Dask
client, … as in :func:`optimizers.minimize`), in parallel, writing ``out["F"]`` in row order.  pymoo's
termination, callbacks, checkpoints and display work unchanged.  Use it as a context manager (or call
:meth:`close`) so that worker processes are released.

``objectives``: ``None`` minimises the fitness (one objective); a sequence of keys of
``Evaluation.objectives`` makes a multi-objective problem with one column of ``F`` per key (all
minimised), for NSGA-II and the like.  ``constraints=True`` (a problem with ``constraint_names``): pymoo's
``G``, one column per name (``n_ieq_constr``; ≤ 0 feasible), which its algorithms rank by feasibility first;
a failed evaluation is given ``PENALTY_FITNESS`` in each.  ``evaluations`` counts what was evaluated; ``history`` keeps
every ``(x, Evaluation)`` in evaluation order.

Snippet (pymoo's GA for 60 evaluations on the cheap stand-in problem)::

    from pymoo.algorithms.soo.nonconvex.ga import GA
    from pymoo.optimize import minimize
    from optimizers import QuadraticProblem
    from optimizers.integrations.pymoo import PymooProblem

    with PymooProblem(QuadraticProblem(4)) as problem:
        res = minimize(problem, GA(pop_size=10), ("n_eval", 60), seed=1)
    print(res.X, res.F, problem.evaluations)
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
from pymoo.core.problem import Problem as _PymooBase

from ..executors import check_executor, make_backend
from ..problem import PENALTY_FITNESS, Evaluation, Problem
from ._points import check_constraints, check_point

__all__ = ["PymooProblem"]


class PymooProblem(_PymooBase):
    """``problem`` as a pymoo problem over its box; populations are evaluated on ``executor``."""

    def __init__(self, problem: Problem, *, objectives: Sequence[str] | None = None, executor=None,
                 n_workers: int = 1, constraints: bool = False):
        self.problem = problem
        self.constraints = check_constraints(problem, constraints)
        self.objectives = None if objectives is None else tuple(objectives)
        if self.objectives is not None and not self.objectives:
            raise ValueError("objectives must name at least one key of Evaluation.objectives, or be None")
        check_executor(executor, n_workers)  # "bogus", n_workers=0 or 2.0: refused here, not at the first batch
        self.executor, self.n_workers = executor, n_workers
        self._backend = None
        self.evaluations = 0
        self.history: list[tuple[np.ndarray, Evaluation]] = []
        space = problem.space
        super().__init__(n_var=space.dim, n_obj=1 if self.objectives is None else len(self.objectives),
                         n_ieq_constr=len(problem.constraint_names) if constraints else 0,
                         xl=space.lower.copy(), xu=space.upper.copy())

    def _values(self, ev: Evaluation) -> list[float]:
        if self.objectives is None:
            return [ev.fitness]
        missing = [k for k in self.objectives if k not in ev.objectives]
        if missing:
            raise ValueError(f"objective(s) {', '.join(map(repr, missing))} not in the evaluation; "
                             f"available: fitness, {', '.join(ev.objectives)}")
        return [float(ev.objectives[k]) for k in self.objectives]

    def evaluate(self, X, *args, **kwargs):
        """pymoo's ``evaluate``, after every point of ``X`` (one point, or ``n × d``) is checked: type, shape,
        finiteness and box (a ``TypeError``/``ValueError`` naming ``X[i]``; nothing is evaluated)."""
        if isinstance(X, (str, bytes)) or np.ndim(X) not in (1, 2):
            raise TypeError(f"X must be a population of points (n × {self.problem.space.dim}) or one point, "
                            f"got {type(X).__name__} {X!r:.60}")
        for i, x in enumerate(np.atleast_2d(np.asarray(X, dtype=object) if np.ndim(X) else X)):
            check_point(self.problem.space, np.asarray(list(x)), f"X[{i}]")
        return super().evaluate(X, *args, **kwargs)

    def _evaluate(self, X, out, *args, **kwargs):
        X = np.atleast_2d(np.asarray(X, float))
        if self._backend is None:
            self._backend = make_backend(self.executor, self.n_workers, self.problem).__enter__()
        done = {o.index: o for o in self._backend.run(list(enumerate(X)))}
        F = np.empty((len(X), self.n_obj))
        G = np.full((len(X), self.n_ieq_constr), PENALTY_FITNESS)
        for i, x in enumerate(X):
            ev = done[i].evaluation
            self.history.append((x.copy(), ev))
            F[i] = self._values(ev) if not done[i].error else [ev.fitness] * self.n_obj
            if self.n_ieq_constr and ev.constraints:
                G[i] = ev.constraints
        self.evaluations += len(X)
        out["F"] = F
        if self.n_ieq_constr:
            out["G"] = G

    def close(self) -> None:
        """Release the executor's workers (a new evaluation starts them again)."""
        if self._backend is not None:
            backend, self._backend = self._backend, None
            backend.__exit__(None, None, None)

    def __enter__(self):
        return self

    def __exit__(self, *exc):
        self.close()

    def __getstate__(self):  # pymoo deep-copies problems for checkpoints; workers are not copied
        state = dict(self.__dict__)
        state["_backend"] = None
        return state
