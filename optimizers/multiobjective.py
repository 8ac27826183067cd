"""Multi-objective optimisation: Pareto dominance, non-dominated sorting, hypervolume, the plugin base.

All objectives are **minimised**.  Point ``a`` *dominates* ``b`` when ``a_i ≤ b_i`` for every objective
and ``a_i < b_i`` for at least one; the *non-dominated set* (the Pareto front of a finite set) is the
points no other point dominates.  The *hypervolume* of a set with respect to a reference point ``r`` is
the Lebesgue measure of the region dominated by the set and bounded by ``r`` (Zitzler & Thiele 1998);
points that do not strictly dominate ``r`` add nothing.  It is computed exactly by ``moocore`` (the
library pymoo's own ``Hypervolume`` indicator calls).

A multi-objective problem is a :class:`~optimizers.problem.Problem` with ``objective_names`` (two or
more): its :class:`~optimizers.problem.Evaluation` carries ``values``, one number per name, besides the
scalar ``fitness`` (which the history and the single-objective plugins keep using — for the hexapod,
Eq. 13).  ``minimize`` records the values in each evaluation's objectives under those names (so the
store's objectives JSON holds them and a resumed run reads them back), and hands them to a
:class:`MultiObjectiveOptimizer` with its ``tell``.  An evaluation that failed entirely (a crashed
worker) has no values; it is told :data:`~optimizers.problem.PENALTY_FITNESS` on every objective.

:class:`DTLZ2Problem` (pymoo's DTLZ2, Deb et al. 2005) is the cheap stand-in for tests and examples: its
Pareto front is the part of the unit sphere in the positive orthant.
"""

from __future__ import annotations

import math
from abc import abstractmethod
from collections.abc import Mapping, Sequence
from typing import ClassVar

import numpy as np

from .base import Optimizer
from .problem import PENALTY_FITNESS, ElementwiseProblem, Evaluation, ParameterSpace

__all__ = ["dominates", "non_dominated", "non_dominated_sort", "hypervolume", "hypervolume_trace", "knee_point",
           "MultiObjectiveOptimizer", "is_multi_objective", "recorded_vector", "DTLZ2Problem"]


# ---------------------------------------------------------------------------------------------- dominance
def dominates(a, b) -> bool:
    """Whether ``a`` Pareto-dominates ``b`` (minimisation): no worse in every objective, better in one."""
    a, b = np.asarray(a, float), np.asarray(b, float)
    return bool(np.all(a <= b) and np.any(a < b))


def _dominance_matrix(F: np.ndarray) -> np.ndarray:
    """``D[i, j]`` is True when point ``i`` dominates point ``j``."""
    le = np.all(F[:, None, :] <= F[None, :, :], axis=2)
    lt = np.any(F[:, None, :] < F[None, :, :], axis=2)
    return le & lt


def non_dominated(F) -> np.ndarray:
    """Boolean mask of the points of ``F`` (n × m) that no other point dominates (duplicates all kept)."""
    F = np.atleast_2d(np.asarray(F, float))
    if len(F) == 0:
        return np.zeros(0, bool)
    return ~_dominance_matrix(F).any(axis=0)


def non_dominated_sort(F) -> np.ndarray:
    """The front index (rank 0 = non-dominated) of each point: Deb et al.'s (2002) non-dominated sorting.

    Rank ``k`` holds the points dominated only by points of ranks below ``k``.
    """
    F = np.atleast_2d(np.asarray(F, float))
    D = _dominance_matrix(F)
    n_dominators = D.sum(axis=0)
    rank = np.full(len(F), -1)
    current = np.flatnonzero(n_dominators == 0)
    k = 0
    while current.size:
        rank[current] = k
        n_dominators = n_dominators - D[current].sum(axis=0)
        n_dominators[rank >= 0] = -1
        current = np.flatnonzero(n_dominators == 0)
        k += 1
    return rank


def hypervolume(F, reference) -> float:
    """Hypervolume of the points ``F`` (n × m, minimised) up to ``reference`` (m,), exact (``moocore``).

    Points that do not strictly dominate ``reference`` contribute nothing; an empty set has volume 0.
    """
    import moocore

    ref = np.asarray(reference, float)
    F = np.asarray(F, float).reshape(-1, ref.size)
    if not np.all(np.isfinite(ref)):
        raise ValueError(f"the hypervolume reference point must be finite, got {ref.tolist()}")
    F = F[np.all(F < ref, axis=1)]
    if len(F) == 0:
        return 0.0
    return float(moocore.hypervolume(F, ref=ref))


def hypervolume_trace(F, reference) -> np.ndarray:
    """``h[n]``: the hypervolume of the first ``n + 1`` points of ``F`` (in evaluation order) up to ``reference``
    (the anytime hypervolume of a run: its front after each evaluation)."""
    F = np.asarray(F, float).reshape(-1, np.size(reference))
    out = np.zeros(len(F))
    front = np.empty((0, F.shape[1]))
    value = 0.0
    for n, f in enumerate(F):
        if np.all(np.isfinite(f)) and not any(np.all(g <= f) for g in front):  # new and not weakly dominated
            front = np.vstack([front[~(np.all(f <= front, axis=1))], f])
            value = hypervolume(front, reference)
        out[n] = value
    return out


def knee_point(F) -> int:
    """Index of the knee (compromise) point of a front ``F``, as used by ``hexapod-gym pareto``.

    Definition (ours, a common one): each objective is scaled to [0, 1] by its minimum and maximum over
    the non-dominated points of ``F``; the knee is the non-dominated point nearest (Euclidean) to the ideal
    point (0, …, 0) in that scaling.  An objective constant over the front is ignored; ties go to the
    lowest index.
    """
    F = np.atleast_2d(np.asarray(F, float))
    if len(F) == 0:
        raise ValueError("knee_point needs at least one point")
    nd = np.flatnonzero(non_dominated(F))
    G = F[nd]
    lo, span = G.min(axis=0), np.ptp(G, axis=0)
    Z = np.where(span > 0, (G - lo) / np.where(span > 0, span, 1.0), 0.0)
    return int(nd[int(np.argmin(np.sqrt((Z**2).sum(axis=1))))])


def recorded_vector(objectives: Mapping[str, float], names: Sequence[str]) -> np.ndarray:
    """The values of ``names`` in an evaluation's objectives; a failed evaluation (none of them recorded)
    gets :data:`~optimizers.problem.PENALTY_FITNESS` on every objective."""
    if not any(n in objectives for n in names):
        return np.full(len(names), PENALTY_FITNESS)
    return np.array([float(objectives[n]) for n in names])


# ---------------------------------------------------------------------------------------------- plugins
class MultiObjectiveOptimizer(Optimizer):
    """Base of the multi-objective plugins: ``tell`` receives each point's objective vector.

    Constructed as every plugin, plus ``n_objectives`` (``minimize`` passes the problem's); a plugin
    declares the numbers of objectives it supports in :attr:`objectives_supported` (inclusive range,
    ``None``: no upper limit) and implements ``_tell_vectors(units, values)`` instead of ``_tell``.
    The base keeps the scalar ``fitness`` best (``recommend``) as every plugin does, and the
    non-dominated set of everything told (:meth:`front`), the first of identical vectors.
    """

    objectives_supported: ClassVar[tuple[int, int | None]] = (2, None)
    _CONFIG = (*Optimizer._CONFIG, "n_objectives")

    def __init__(self, space: ParameterSpace, seed: int = 0, *, budget: int | None = None, n_objectives: int = 2,
                 **options):
        lo, hi = self.objectives_supported
        if isinstance(n_objectives, bool) or not isinstance(n_objectives, (int, np.integer)) or not (
                lo <= n_objectives <= (hi if hi is not None else math.inf)):
            raise ValueError(f"{self.name}: n_objectives must be an integer in [{lo}, {hi if hi else 'inf'}], "
                             f"got {n_objectives!r}")
        self.n_objectives = int(n_objectives)
        self.front_units = np.empty((0, space.dim))
        self.front_values = np.empty((0, self.n_objectives))
        self._told_values: np.ndarray | None = None
        super().__init__(space, seed, budget=budget, **options)

    @abstractmethod
    def _tell_vectors(self, units: np.ndarray, values: np.ndarray) -> None:
        """Learn the objective vectors (``len(units)`` × ``n_objectives``) of a prefix of the last ask."""

    def tell(self, xs: Sequence[np.ndarray], fitnesses: Sequence[float], values=None, constraints=None) -> None:
        """Learn the scalar fitnesses and the objective vectors (``len(xs)`` × ``n_objectives``) of the
        last asked points (or a prefix), in order (and a constrained plugin's constraint values)."""
        if values is None:
            raise ValueError(f"{self.name}: a multi-objective optimiser's tell() needs the objective vectors")
        V = np.asarray(values, dtype=float)
        if V.shape != (len(xs), self.n_objectives) or not np.all(np.isfinite(V)):
            raise ValueError(f"{self.name}: tell() needs {len(xs)} × {self.n_objectives} finite objective "
                             f"values, got shape {V.shape}")
        self._told_values = V
        try:
            super().tell(xs, fitnesses, constraints)
        finally:
            self._told_values = None

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        values = self._told_values
        U = np.vstack([self.front_units, units])
        V = np.vstack([self.front_values, values])
        _, first = np.unique(V, axis=0, return_index=True)
        keep = np.zeros(len(V), bool)
        keep[first] = True
        keep &= non_dominated(V)
        self.front_units, self.front_values = U[keep], V[keep]
        self._tell_vectors(units, values)

    def front(self) -> tuple[np.ndarray, np.ndarray]:
        """The non-dominated points told so far (in the parameter box) and their objective vectors."""
        xs = np.clip(self.space.from_unit(self.front_units), self.space.lower, self.space.upper)
        return xs, self.front_values.copy()


def is_multi_objective(factory) -> bool:
    """Whether an optimiser factory (a plugin class or a configured factory) builds a
    :class:`MultiObjectiveOptimizer`."""
    cls = getattr(factory, "cls", factory)
    return isinstance(cls, type) and issubclass(cls, MultiObjectiveOptimizer)


# ---------------------------------------------------------------------------------------------- stand-in
class DTLZ2Problem(ElementwiseProblem):
    """pymoo's DTLZ2 (Deb, Thiele, Laumanns & Zitzler 2005) as a cheap multi-objective stand-in.

    ``n_objectives`` objectives ``f1 … fm`` over ``dim`` variables in [0, 1]; the Pareto front is
    ``Σ f_i² = 1, f_i ≥ 0`` (reached when the last ``dim − m + 1`` variables are 0.5).  The scalar
    ``fitness`` is ``Σ f_i``.  ``x0`` is the box corner 1 (far from the front).  Microseconds each.
    """

    def __init__(self, dim: int = 6, n_objectives: int = 2):
        from pymoo.problems.many.dtlz import DTLZ2

        if not (isinstance(n_objectives, int) and 2 <= n_objectives < dim):
            raise ValueError(f"n_objectives must be an integer in [2, dim − 1 = {dim - 1}], got {n_objectives!r}")
        self._dtlz2 = DTLZ2(n_var=dim, n_obj=n_objectives)
        self.objective_names = tuple(f"f{i + 1}" for i in range(n_objectives))
        self.space = ParameterSpace(tuple(f"x{i}" for i in range(dim)), np.zeros(dim), np.ones(dim), np.ones(dim))

    def evaluate(self, x) -> Evaluation:
        F = np.asarray(self._dtlz2.evaluate(np.asarray(x, float)[None, :]), float).reshape(-1)
        return Evaluation(float(F.sum()), {}, values=tuple(F.tolist()))
