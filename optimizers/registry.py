"""Optimiser plugins by name: the built-ins, ``ng:<nevergrad name>``, ``optuna:<sampler class>``, and entry points.

A *factory* is anything called as ``factory(space, seed, budget=None, **options)`` that returns an
:class:`~optimizers.base.Optimizer`: a plugin class, a configured factory (``PSO.configure(popsize=120)``)
or a function.  Third-party packages register theirs in the entry-point group ``hexapod_gym.optimizers``::

    [project.entry-points."hexapod_gym.optimizers"]
    es = "my_package.es:OnePlusLambdaES"

Entry points are loaded the first time a name is looked up; a built-in or :func:`register`-ed name wins
over an entry point of the same name.
"""

from __future__ import annotations

import importlib
import importlib.metadata
import warnings
from collections.abc import Callable

from .base import Optimizer
from .extras import missing_extra
from .problem import ParameterSpace

__all__ = ["ENTRY_POINT_GROUP", "BUILTIN", "register", "available", "create", "factory"]

ENTRY_POINT_GROUP = "hexapod_gym.optimizers"

Factory = Callable[..., Optimizer]

#: The built-in plugins as ``"module:attribute"``, imported when first looked up (``optimizers.<attribute>``
#: reaches the same classes).
BUILTIN = {"pso": "optimizers.pso:PSO", "cmaes": "optimizers.cmaes:CMAES", "ga": "optimizers.ga:GA",
            "random": "optimizers.random_search:RandomSearch", "two-step": "optimizers.two_step:TwoStep",
            "mf-halving": "optimizers.multi_fidelity:SuccessiveHalving"}
#: Constrained built-ins (``Optimizer.constrained``): they need a problem with constraint_names.
BUILTIN["cga"] = "optimizers.ga:ConstrainedGA"
#: Multi-objective built-ins (``optimizers.multiobjective``): they need a problem with two or more objectives.
BUILTIN.update({"nsga2": "optimizers.mo_pymoo:NSGA2", "nsga3": "optimizers.mo_pymoo:NSGA3",
                 "smsemoa": "optimizers.mo_pymoo:SMSEMOA", "moead": "optimizers.mo_pymoo:MOEAD",
                 "mo-random": "optimizers.mo_random:MultiObjectiveRandomSearch"})
_REGISTRY: dict[str, Factory] = {}
_NG_PREFIX = "ng:"
_OPTUNA_PREFIX = "optuna:"


def register(name: str, factory: Factory, *, replace: bool = False) -> None:
    """Make ``factory`` available as ``name`` (``replace=True`` to overwrite an existing name)."""
    if not isinstance(name, str) or not name or name.startswith((_NG_PREFIX, _OPTUNA_PREFIX)):
        raise ValueError(f"plugin name must be a non-empty string not starting with {_NG_PREFIX!r} or "
                         f"{_OPTUNA_PREFIX!r}, got {name!r}")
    if not callable(factory):
        raise ValueError(f"factory for {name!r} must be callable, got {factory!r}")
    if (name in _REGISTRY or name in BUILTIN) and not replace and _REGISTRY.get(name) is not factory:
        raise ValueError(f"optimiser {name!r} is already registered; pass replace=True to overwrite it")
    _REGISTRY[name] = factory


def _entry_points() -> dict[str, importlib.metadata.EntryPoint]:
    return {ep.name: ep for ep in importlib.metadata.entry_points(group=ENTRY_POINT_GROUP)}


def available() -> list[str]:
    """Registered names (built-in, registered, entry points), sorted; any ``ng:<name>`` works besides."""
    return sorted(set(BUILTIN) | set(_REGISTRY) | set(_entry_points()))


def factory(name: str) -> Factory:
    """The factory registered as ``name``; unknown names raise a ``ValueError`` listing the valid ones."""
    if name.startswith(_NG_PREFIX):
        from .nevergrad_plugin import nevergrad_factory

        return nevergrad_factory(name[len(_NG_PREFIX):])
    if name.startswith(_OPTUNA_PREFIX):  # "optuna:<sampler class>", any sampler of the installed Optuna
        from .optuna_plugin import optuna_factory

        return optuna_factory(name[len(_OPTUNA_PREFIX):])
    if name not in _REGISTRY and name in BUILTIN:
        module, attribute = BUILTIN[name].split(":")
        try:
            loaded_module = importlib.import_module(module)
        except ModuleNotFoundError as exc:  # a plugin whose extra is not installed (ga: pymoo)
            error = missing_extra(exc, f"optimizer {name!r}")
            if error is None:
                raise
            raise error from None
        _REGISTRY[name] = getattr(loaded_module, attribute)
    if name not in _REGISTRY:
        ep = _entry_points().get(name)
        if ep is not None:
            try:
                loaded = ep.load()
            except Exception as exc:  # a broken third-party plugin must not hide the others
                warnings.warn(f"optimiser plugin {name!r} ({ep.value}) failed to load: {exc}", stacklevel=2)
            else:
                register(name, loaded)
    if name not in _REGISTRY:
        raise ValueError(f"unknown optimiser {name!r}; valid: {', '.join(available())}, "
                         f"or 'ng:<name>' for any nevergrad optimiser (e.g. 'ng:NGOpt'), 'optuna:<SamplerName>' for "
                         f"any Optuna sampler (e.g. 'optuna:TPESampler')")
    return _REGISTRY[name]


def create(name: str, space: ParameterSpace, seed: int = 0, *, budget: int | None = None, **options) -> Optimizer:
    """A new optimiser ``name`` over ``space``, seeded, with ``options`` (validated by the plugin)."""
    return factory(name)(space, seed, budget=budget, **options)
