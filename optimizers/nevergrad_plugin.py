"""Any nevergrad optimiser, by its registry name: ``"ng:NGOpt"``, ``"ng:DE"``, ``"ng:TwoPointsDE"``, ….

The parametrization is an ``ng.p.Array`` in the unit cube (``lower=0, upper=1``, nevergrad's default
bouncing bounds, σ = 1/6 of the box), seeded through its ``random_state``.  It starts at nevergrad's default
for a bounded array, the centre of the box; ``start_at_x0=True`` starts it at ``space.x0_in_box()``
instead.  (nevergrad centres its sampling on the start: from a corner of the box, where ``x0_in_box`` puts
every component of ``x0`` that lies outside, NGOpt on the 4-d quadratic reached fitness ≈ 2.0–2.4 after 60
evaluations, against ≈ 1.02–1.06 from the centre; 4 seeds each.)

The optimiser is built with ``budget`` (the run's budget, which ``NGOpt`` uses to pick an algorithm) and
``num_workers = popsize``: each batch is ``popsize`` successive ``ask()`` calls, told one by one in order.
Partial last batch: only the evaluated candidates are told (nevergrad allows asked-but-untold ones).

Compatibility: nevergrad ≤ 1.0.12 converts a one-element array to ``float`` inside its meta-model
(``nevergrad/optimization/metamodel.py``, ``loss_function_sm``; nevergrad issue #1612), which NumPy ≥ 2.4
refuses, so ``NGOpt`` crashes on learnable problems.  :func:`_patch_metamodel_float` gives that one module
a ``float`` that takes the single element of such an array — the conversion it meant — and is a no-op on
NumPy versions that still accept it.
"""

from __future__ import annotations

import builtins
import functools

import numpy as np

from .base import ConfiguredOptimizer, Optimizer, Option

__all__ = ["NevergradOptimizer", "nevergrad_factory"]


def _single_float(value) -> float:
    arr = np.asarray(value)
    return builtins.float(arr.reshape(-1)[0] if arr.ndim > 0 and arr.size == 1 else value)


@functools.cache
def _patch_metamodel_float() -> None:
    try:
        builtins.float(np.zeros(1))
    except TypeError:
        from nevergrad.optimization import metamodel

        metamodel.float = _single_float


class NevergradOptimizer(Optimizer):
    """A nevergrad optimiser (``optimizer`` = its name in ``nevergrad.optimizers.registry``)."""

    name = "ng"
    budget_dependence = "nevergrad builds its optimiser for the budget (NGOpt chooses its algorithm by it)"
    libraries = ("nevergrad",)
    options = {
        "optimizer": Option("NGOpt", "name in nevergrad.optimizers.registry", str),
        "popsize": Option(8, "candidates per batch, nevergrad's num_workers", int, 1),
        "start_at_x0": Option(False, "start at the problem's x0 (projected onto the box), not the centre", bool),
    }

    @classmethod
    def validate_options(cls, options):
        import nevergrad as ng

        config = super().validate_options(options)
        if config["optimizer"] not in ng.optimizers.registry:
            raise ValueError(f"ng: option 'optimizer' must be a name in nevergrad.optimizers.registry "
                             f"(e.g. NGOpt, DE, TwoPointsDE, CMA, PSO, OnePlusOne), got {config['optimizer']!r}")
        return config

    def _setup(self) -> None:
        import nevergrad as ng

        _patch_metamodel_float()
        if self.config["start_at_x0"]:
            param = ng.p.Array(init=self.space.to_unit(self.space.x0_in_box()), lower=0.0, upper=1.0)
        else:
            param = ng.p.Array(shape=(self.space.dim,), lower=0.0, upper=1.0)
        param.random_state = np.random.RandomState(self.seed)
        cls = ng.optimizers.registry[self.config["optimizer"]]
        self.ng = cls(parametrization=param, budget=self.budget, num_workers=self.config["popsize"])
        self._pending: list = []

    def _ask(self) -> np.ndarray:
        self._pending = [self.ng.ask() for _ in range(self.config["popsize"])]
        return np.array([c.value for c in self._pending], dtype=float)

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        for cand, f in zip(self._pending, fitnesses.tolist()):
            self.ng.tell(cand, f)
        self._pending = []


def nevergrad_factory(name: str) -> ConfiguredOptimizer:
    """The factory of ``"ng:<name>"``: :class:`NevergradOptimizer` with ``optimizer=name`` preset."""
    factory = NevergradOptimizer.configure(optimizer=name)
    factory.name = f"ng:{name}"
    return factory
