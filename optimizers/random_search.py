"""Uniform random search in the box: the baseline every optimiser must beat.

Each batch is ``popsize`` independent points, uniform in the box (``x0`` is not used).  The asks never
depend on the tells, so a partial last batch needs no handling.
"""

from __future__ import annotations

import numpy as np

from .base import Optimizer, Option

__all__ = ["RandomSearch"]


class RandomSearch(Optimizer):
    """Independent uniform samples of the box, ``popsize`` per batch."""

    name = "random"
    budget_dependence = ""  # the budget only truncates the last generation
    options = {"popsize": Option(16, "points per batch (evaluated in parallel)", int, 1)}

    def _setup(self) -> None:
        self.rng = np.random.default_rng(self.seed)

    def _ask(self) -> np.ndarray:
        return self.rng.random((self.config["popsize"], self.space.dim))

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        pass
