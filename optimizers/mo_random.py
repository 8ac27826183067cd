"""Uniform random search for multi-objective problems: the baseline every multi-objective plugin must beat.

Each batch is ``popsize`` independent points, uniform in the box (``x0`` is not used); the asks never
depend on the tells.  What it keeps is the non-dominated set of every point told
(:meth:`~optimizers.multiobjective.MultiObjectiveOptimizer.front`), as every multi-objective plugin does.
"""

from __future__ import annotations

import numpy as np

from .base import Option
from .multiobjective import MultiObjectiveOptimizer

__all__ = ["MultiObjectiveRandomSearch"]


class MultiObjectiveRandomSearch(MultiObjectiveOptimizer):
    """Independent uniform samples of the box, ``popsize`` per batch; keeps the non-dominated set."""

    name = "mo-random"
    budget_dependence = ""  # the budget only truncates the last generation
    options = {"popsize": Option(16, "points per batch (evaluated in parallel)", int, 1)}

    def _setup(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def _ask(self) -> np.ndarray:
        return self.rng.random((self.config["popsize"], self.space.dim))

    def _tell_vectors(self, units: np.ndarray, values: np.ndarray) -> None:
        pass
