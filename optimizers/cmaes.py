"""CMA-ES from the ``cma`` package, in the unit cube ``[0, 1]^d`` of the box.

Starts at ``space.x0_in_box()`` with step size ``sigma0`` (box widths); cma's ``BoundTransform`` keeps every
candidate in the box.  ``popsize`` ``None`` is cma's default ``4 + ⌊3 ln d⌋``.  When cma's own stop criteria
fire (``es.stop()``, e.g. the step size has collapsed) before the budget is spent, the plugin restarts from
a uniformly random point with the same options (``restart=True``), so a run always uses its budget.

Partial last generation: a truncated batch is not told to cma (its update needs at least μ = λ/2
solutions, and nothing is asked afterwards); it still counts for :meth:`recommend`.

Seeding: by default cma draws from NumPy's *global* generator, whose state a checkpoint cannot capture;
the plugin passes cma's ``randn`` option a :class:`_Randn` that draws from a NumPy ``Generator`` seeded
from ``seed``.  It travels with the pickled strategy, so a restored optimiser asks exactly what the
uninterrupted one would have, and the caller's ``np.random`` is neither used nor disturbed.
"""

from __future__ import annotations

import cma
import numpy as np

from .base import Optimizer, Option

__all__ = ["CMAES"]


class _Randn:
    """cma's ``randn(n, dim)`` option: standard normal samples from a seeded ``np.random.Generator``."""

    def __init__(self, rng: np.random.Generator):
        self.rng = rng

    def __call__(self, *shape: int) -> np.ndarray:
        return self.rng.standard_normal(shape)


class CMAES(Optimizer):
    """``cma.CMAEvolutionStrategy`` behind ask / tell; options in :attr:`options`."""

    name = "cmaes"
    budget_dependence = ""  # the budget only truncates the last generation
    libraries = ("cma",)
    options = {
        "popsize": Option(None, "λ, points per generation (None: cma's default 4 + ⌊3 ln d⌋)", int, 2, allow_none=True),
        "sigma0": Option(0.3, "initial step size, in box widths", float, 1e-6, 1.0),
        "restart": Option(True, "restart from a random point when cma's stop criteria fire", bool),
    }

    def _setup(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.restarts = 0
        self._pending: list[np.ndarray] = []
        self.es = self._new_es(self.space.to_unit(self.space.x0_in_box()))

    def _new_es(self, start: np.ndarray) -> cma.CMAEvolutionStrategy:
        randn = _Randn(np.random.default_rng(self.rng.integers(2**63)))
        opts = {"bounds": [0.0, 1.0], "randn": randn, "seed": np.nan, "verbose": -9, "verb_log": 0, "verb_disp": 0}
        if self.config["popsize"] is not None:
            opts["popsize"] = self.config["popsize"]
        return cma.CMAEvolutionStrategy(np.asarray(start, float), self.config["sigma0"], opts)

    def _ask(self) -> np.ndarray:
        self._pending = self.es.ask()
        return np.array(self._pending)

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        pending, self._pending = self._pending, []
        if len(units) < len(pending):
            return
        self.es.tell(pending, fitnesses.tolist())
        if self.config["restart"] and self.es.stop():
            self.restarts += 1
            self.es = self._new_es(self.rng.random(self.space.dim))
