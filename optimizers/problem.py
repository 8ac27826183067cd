"""What an optimiser minimises: a parameter space and a deterministic, picklable evaluation.

``Problem`` is the contract between the optimiser plugins and whatever they optimise, as in pymoo: a problem
evaluates a batch of points (``evaluate_batch``), and ``evaluate(x)`` is the batch of one.  A problem that is
simpler to write one point at a time subclasses :class:`ElementwiseProblem` and defines ``evaluate``; its
batches are evaluated point after point.  The hexapod problem (``hexapod_gym.app.problem.HexapodProblem``, in
the application above this package) simulates each batch of morphologies together; ``QuadraticProblem`` is a
cheap point-wise stand-in with a known optimum, for tests and examples.
"""

from __future__ import annotations

import math
from abc import ABC, abstractmethod
from collections.abc import Generator, Mapping, Sequence
from dataclasses import dataclass, field

import numpy as np

__all__ = ["ParameterSpace", "Evaluation", "Problem", "ElementwiseProblem", "QuadraticProblem", "SubspaceProblem",
           "PENALTY_FITNESS"]

#: Fitness recorded for an evaluation that could not be completed at all (a crashed worker, twice).
#: Finite, so every optimiser can rank it; far above any walking design (the initial structure scores 12).
PENALTY_FITNESS = 1.0e3


@dataclass(frozen=True)
class ParameterSpace:
    """Named box: the search limits of the optimised parameters, and the point to start from.

    ``x0`` may lie outside the box (the paper's initial structure does for three parameters); an
    optimiser that needs a starting point inside uses :meth:`x0_in_box` and says so.
    """

    names: tuple[str, ...]
    lower: np.ndarray
    upper: np.ndarray
    x0: np.ndarray

    def __post_init__(self) -> None:
        object.__setattr__(self, "names", tuple(self.names))
        for attr in ("lower", "upper", "x0"):
            arr = np.asarray(getattr(self, attr), dtype=float).copy()
            arr.setflags(write=False)
            object.__setattr__(self, attr, arr)
        n = len(self.names)
        if not (self.lower.shape == self.upper.shape == self.x0.shape == (n,)):
            raise ValueError(f"lower, upper and x0 must each have {n} values, one per name")
        if len(set(self.names)) != n:
            raise ValueError("parameter names must be unique")
        bad = [nm for nm, lo, hi in zip(self.names, self.lower, self.upper) if not (lo < hi)]
        if bad:
            raise ValueError(f"lower < upper is required for every parameter; not so for {', '.join(bad)}")

    @property
    def dim(self) -> int:
        return len(self.names)

    def to_unit(self, x) -> np.ndarray:
        """Scale to [0, 1] by the search limits (values outside the box map outside [0, 1])."""
        return (np.asarray(x, dtype=float) - self.lower) / (self.upper - self.lower)

    def from_unit(self, u) -> np.ndarray:
        return self.lower + np.asarray(u, dtype=float) * (self.upper - self.lower)

    def x0_in_box(self) -> np.ndarray:
        """The starting point projected onto the box (the documented start of box-bound optimisers)."""
        return np.clip(self.x0, self.lower, self.upper)

    def contains(self, x) -> bool:
        x = np.asarray(x, dtype=float)
        return bool(np.all(x >= self.lower) and np.all(x <= self.upper))

    def as_dict(self, x) -> dict[str, float]:
        return dict(zip(self.names, np.asarray(x, dtype=float).tolist()))

    def vector(self, values: Mapping[str, float]) -> np.ndarray:
        unknown = [k for k in values if k not in self.names]
        if unknown:
            raise ValueError(f"unknown parameter(s) {', '.join(map(repr, unknown))}; valid: {', '.join(self.names)}")
        missing = [k for k in self.names if k not in values]
        if missing:
            raise ValueError(f"missing parameter(s) {', '.join(missing)}")
        return np.array([float(values[k]) for k in self.names])


@dataclass
class Evaluation:
    """The outcome of one evaluation.

    ``fitness`` is always finite.  ``objectives`` holds any further numbers worth keeping in the history
    (per-scenario objectives, ``"<scenario>.fitness"``, ...), flat ``name → float``.  ``flags`` names what
    went wrong, if anything (``"fall"``, ``"diverged"``, ``"ik_failure"``, ``"worker_failed"``), so that a
    penalty never hides.  ``values`` is the objective vector of a multi-objective problem, one finite
    number per ``problem.objective_names`` (empty for a single-objective problem; see
    :mod:`optimizers.multiobjective`).  ``constraints``: one finite value per ``problem.constraint_names``, each
    ≤ 0 where the point is feasible (empty for an unconstrained problem); ``fitness`` keeps whatever penalties
    the problem folds in, for the optimisers that do not read constraints.
    """

    fitness: float
    objectives: dict[str, float] = field(default_factory=dict)
    flags: tuple[str, ...] = ()
    values: tuple[float, ...] = ()
    constraints: tuple[float, ...] = ()

    def __post_init__(self) -> None:
        self.fitness = float(self.fitness)
        if not math.isfinite(self.fitness):
            raise ValueError(f"fitness must be finite, got {self.fitness}")
        self.flags = tuple(self.flags)
        self.values = tuple(float(v) for v in self.values)
        if not all(math.isfinite(v) for v in self.values):
            raise ValueError(f"objective values must be finite, got {self.values}")
        self.constraints = tuple(float(v) for v in self.constraints)
        if not all(math.isfinite(v) for v in self.constraints):
            raise ValueError(f"constraint values must be finite, got {self.constraints}")

    @property
    def penalised(self) -> bool:
        return bool(self.flags)

    @property
    def feasible(self) -> bool:
        """Every constraint value ≤ 0 (True for an unconstrained problem)."""
        return all(v <= 0 for v in self.constraints)


class Problem(ABC):
    """Minimise ``evaluate(x).fitness`` over ``space``; a subclass defines :meth:`evaluate_batch`.

    Implementations must be deterministic (same ``x`` → same result, bit for bit, in any process and in any
    batch) and picklable (they are shipped to worker processes and Dask workers).  A problem written one point
    at a time subclasses :class:`ElementwiseProblem` instead.

    A multi-objective problem names its objectives in ``objective_names`` (two or more) and returns
    their values in ``Evaluation.values``, in that order; ``fitness`` stays a scalar summary of them.

    A constrained problem names its constraints in ``constraint_names`` and returns their values (≤ 0:
    feasible) in ``Evaluation.constraints``, in that order; ``minimize`` records them in the history under those
    names, with a ``feasible`` column, and tells them to a plugin that reads constraints.
    """

    space: ParameterSpace
    objective_names: tuple[str, ...] = ()
    constraint_names: tuple[str, ...] = ()
    #: A value no evaluation's ``fitness`` can go below, if the problem knows one (e.g. a sum of
    #: non-negative terms: 0); ``-inf`` when unknown.  Adapters that want an optimum bound read it (ioh).
    fitness_lower_bound: float = -math.inf
    #: The problem's fidelity levels by name, the cheapest first and its own last (empty: it has one level); a
    #: multi-fidelity optimiser evaluates a cheaper one through :meth:`at_fidelity`.
    fidelities: tuple[str, ...] = ()

    def at_fidelity(self, name: str) -> Problem:
        """The same problem (space, parameters) evaluated at the fidelity level ``name`` (one of :attr:`fidelities`)."""
        if name not in self.fidelities:
            valid = ", ".join(map(repr, self.fidelities)) or "none: the problem has one level"
            raise ValueError(f"fidelity {name!r} is not a level of {type(self).__name__}; valid: {valid}")
        raise NotImplementedError(f"{type(self).__name__} names fidelity levels but does not define at_fidelity")

    @property
    def n_objectives(self) -> int:
        """The number of objectives (1 for a single-objective problem, which minimises ``fitness``)."""
        return max(len(self.objective_names), 1)

    @abstractmethod
    def evaluate_batch(self, points: Sequence[Sequence[float]], *, threads: int = 1) -> list[Evaluation]:
        """Evaluate several points in one call; the evaluations in the order of ``points``.

        Each must be what the point gives in any other batch, bit for bit.  ``threads``: how many threads the
        call may use (the cores it was given).
        """

    def evaluate(self, x: Sequence[float]) -> Evaluation:
        """The evaluation of one point: the batch of one."""
        return self.evaluate_batch([x])[0]

    def evaluate_stages(self, x: Sequence[float]) -> Generator[tuple[int, float, float], None, Evaluation]:
        """The evaluation of one point in stages, for a pruner (Optuna's ``trial.report``/``should_prune``): a
        generator that yields ``(stage, running fitness, cost so far)`` after each stage (stages 1, 2, …; the
        running fitness: the fitness of what has run so far, comparable between points at the same stage; the
        cost in the problem's own unit) and returns :meth:`evaluate`'s evaluation, bit for bit.  Closing it
        early stops the evaluation.  The default: no stage before the end, the whole evaluation at once."""
        evaluation = self.evaluate(x)
        yield from ()
        return evaluation

    @property
    def evaluates_batches(self) -> bool:
        """Whether ``minimize``'s backends hand this problem whole batches (a generation, or a worker's share)
        in one ``evaluate_batch`` call; an :class:`ElementwiseProblem` is evaluated one point at a time instead,
        each result stored as it completes."""
        return True

    def parameters(self, x) -> dict[str, float]:
        """All parameters of the design at ``x`` by name (the optimised ones and any fixed ones)."""
        return self.space.as_dict(x)

    def warm_up(self) -> None:  # noqa: B027 - an optional hook, deliberately a no-op by default
        """Optional: pay the one-time costs of evaluating in this process (build models, compile, compute
        references) so that they do not count as the first evaluation's time.  Each worker process runs it
        once before its first evaluation (see :mod:`optimizers.executors`); the default does nothing."""

    def describe(self) -> dict:
        """JSON-able description, stored with a run so that ``resume`` can check it is the same problem."""
        d = {"class": type(self).__qualname__, "names": list(self.space.names),
             "lower": self.space.lower.tolist(), "upper": self.space.upper.tolist()}
        if self.objective_names:
            d["objectives"] = list(self.objective_names)
        return d

    def __call__(self, x: Sequence[float]) -> Evaluation:
        return self.evaluate(x)


class ElementwiseProblem(Problem):
    """A problem written one point at a time: a subclass defines :meth:`evaluate`; a batch is its points one after
    another (and ``minimize``'s backends evaluate it point by point, each result stored as it completes)."""

    @abstractmethod
    def evaluate(self, x: Sequence[float]) -> Evaluation:
        ...

    def evaluate_batch(self, points: Sequence[Sequence[float]], *, threads: int = 1) -> list[Evaluation]:
        """Each point's :meth:`evaluate`, one after another (``threads`` is not used)."""
        return [self.evaluate(x) for x in points]

    @property
    def evaluates_batches(self) -> bool:
        return False


class QuadraticProblem(ElementwiseProblem):
    """A separable weighted quadratic with a known optimum, for tests and examples.

    ``f(x) = offset + Σ_i w_i·((x_i − x*_i)/(upper_i − lower_i))²``; ``x0`` (default: the box corner
    ``lower``) is a deliberately poor start.  Cheap: microseconds per evaluation.

    ``first_at_least``: a constrained stand-in, one constraint ``"first_at_least"`` with the value
    ``first_at_least − u_0`` (``u_0``: the first coordinate scaled to [0, 1] by the box; ≤ 0 feasible); above the
    unconstrained optimum's 0.3 it moves the constrained optimum to ``u_0 = first_at_least``.
    """

    def __init__(self, dim: int = 5, *, weights=None, optimum=None, x0=None, offset: float = 1.0,
                 names: Sequence[str] | None = None, lower=None, upper=None, first_at_least: float | None = None):
        names = tuple(names) if names is not None else tuple(f"x{i}" for i in range(dim))
        dim = len(names)
        lower = np.zeros(dim) if lower is None else np.asarray(lower, float)
        upper = np.ones(dim) if upper is None else np.asarray(upper, float)
        self.weights = np.ones(dim) if weights is None else np.asarray(weights, float)
        self.optimum = (lower + 0.3 * (upper - lower)) if optimum is None else np.asarray(optimum, float)
        self.offset = float(offset)
        self.space = ParameterSpace(names, lower, upper, lower.copy() if x0 is None else np.asarray(x0, float))
        if first_at_least is not None and not (isinstance(first_at_least, (int, float)) and 0 <= first_at_least <= 1):
            raise ValueError(f"first_at_least must be a number in [0, 1] or None, got {first_at_least!r}")
        self.first_at_least = None if first_at_least is None else float(first_at_least)
        self.constraint_names = () if first_at_least is None else ("first_at_least",)

    def evaluate(self, x) -> Evaluation:
        z = (np.asarray(x, dtype=float) - self.optimum) / (self.space.upper - self.space.lower)
        terms = self.weights * z**2
        g = () if self.first_at_least is None else (self.first_at_least - float(self.space.to_unit(x)[0]),)
        return Evaluation(self.offset + float(terms.sum()), {"quadratic_part": float(terms.sum())}, constraints=g)

    def describe(self) -> dict:
        d = super().describe()
        d.update(weights=self.weights.tolist(), optimum=self.optimum.tolist(), offset=self.offset)
        if self.first_at_least is not None:
            d["first_at_least"] = self.first_at_least
        return d


class SubspaceProblem(Problem):
    """``base`` restricted to some of its parameters; the others are held at given values.

    Used by the two-step strategy (paper §5.3–5.4): step 1 optimises the highest-CR parameters with the
    rest at their initial values, step 2 the remaining ones starting from step 1's result.
    """

    def __init__(self, base: Problem, names: Sequence[str], fixed: Mapping[str, float],
                 x0: Mapping[str, float] | None = None):
        names = tuple(names)
        unknown = [n for n in names if n not in base.space.names]
        if unknown:
            raise ValueError(f"unknown parameter(s) {', '.join(unknown)}; valid: {', '.join(base.space.names)}")
        idx = [base.space.names.index(n) for n in names]
        rest = [n for n in base.space.names if n not in names]
        missing = [n for n in rest if n not in fixed]
        if missing:
            raise ValueError(f"the parameters not optimised need fixed values: {', '.join(missing)}")
        self.base = base
        self.objective_names = base.objective_names
        self.constraint_names = base.constraint_names
        self.fixed = {n: float(fixed[n]) for n in rest}
        start = base.space.x0[idx] if x0 is None else np.array([float(x0[n]) for n in names])
        self.space = ParameterSpace(names, base.space.lower[idx], base.space.upper[idx], start)

    def full_vector(self, x) -> np.ndarray:
        values = dict(self.fixed)
        values.update(zip(self.space.names, np.asarray(x, dtype=float).tolist()))
        return self.base.space.vector(values)

    def evaluate(self, x) -> Evaluation:
        return self.base.evaluate(self.full_vector(x))

    def evaluate_batch(self, points, *, threads: int = 1) -> list[Evaluation]:
        return self.base.evaluate_batch([self.full_vector(x) for x in points], threads=threads)

    @property
    def evaluates_batches(self) -> bool:
        return self.base.evaluates_batches

    @property
    def fidelities(self) -> tuple[str, ...]:
        return self.base.fidelities

    def at_fidelity(self, name: str) -> SubspaceProblem:
        return SubspaceProblem(self.base.at_fidelity(name), self.space.names, self.fixed,
                               self.space.as_dict(self.space.x0))

    def warm_up(self) -> None:
        warm_up = getattr(self.base, "warm_up", None)
        if warm_up is not None:
            warm_up()

    def parameters(self, x) -> dict[str, float]:
        return self.base.parameters(self.full_vector(x))

    def describe(self) -> dict:
        return {"class": "SubspaceProblem", "base": self.base.describe(), "names": list(self.space.names),
                "fixed": self.fixed}
