"""Black-box optimiser plugins for hexapod-gym.

``minimize(problem, budget, optimizer="pso", …)`` runs any registered plugin — ``pso`` (the paper's
particle swarm), ``cmaes`` (the ``cma`` package), ``ga`` (pymoo's real-coded GA), ``random``, and
``ng:<name>`` for any nevergrad optimiser, and ``two-step``, the paper's convergence-rate strategy wrapping
any of them; for multi-objective problems ``nsga2``, ``nsga3``, ``smsemoa``, ``moead`` (pymoo) and
``mo-random`` (:mod:`optimizers.multiobjective`) — on a :class:`Problem`, in parallel on a serial, process or Dask
backend, recording every evaluation in a resumable SQLite run store.  New plugins subclass
:class:`Optimizer` and are added with :func:`register` or the entry-point group ``hexapod_gym.optimizers``.

The plugin modules are imported on first use (``cma`` and ``nevergrad`` take about a second each to
import), so a worker process that only evaluates a problem never pays for them.
"""

from __future__ import annotations

import importlib

from . import registry as _registry
from .base import ConfiguredOptimizer, Optimizer, Option
from .extras import MissingExtraError, missing_extra
from .minimize import TIMING_COLUMNS, GenerationInfo, Result, minimize, resume
from .problem import (
    PENALTY_FITNESS,
    ElementwiseProblem,
    Evaluation,
    ParameterSpace,
    Problem,
    QuadraticProblem,
    SubspaceProblem,
)
from .registry import ENTRY_POINT_GROUP, available, create, register
from .store import RunStore

#: The classes and functions of the plugin modules, imported when first used: every built-in plugin of the
#: registry's table (``registry.BUILTIN``, the one list of them) under its class name, and the public names of
#: plugin modules that are not plugins themselves.
_LAZY = {attribute: module.rpartition(".")[2]
         for module, attribute in (path.split(":") for path in _registry.BUILTIN.values())}
_LAZY.update({"NevergradOptimizer": "nevergrad_plugin", "convergence_rate": "convergence",
              "MultiObjectiveOptimizer": "multiobjective", "DTLZ2Problem": "multiobjective"})

__all__ = [
    "minimize", "resume", "Result", "GenerationInfo", "TIMING_COLUMNS",
    "Optimizer", "Option", "ConfiguredOptimizer", "register", "available", "create", "ENTRY_POINT_GROUP",
    "RunStore", "Problem", "ElementwiseProblem", "ParameterSpace", "Evaluation", "QuadraticProblem", "SubspaceProblem",
    "PENALTY_FITNESS", "MissingExtraError", *_LAZY,
]


def __getattr__(name: str):
    if name not in _LAZY:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    try:
        module = importlib.import_module(f".{_LAZY[name]}", __name__)
    except ModuleNotFoundError as exc:  # GA without pymoo: name the extra
        error = missing_extra(exc, f"optimizers.{name}")
        if error is None:
            raise
        raise error from None
    value = getattr(module, name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(_LAZY))
