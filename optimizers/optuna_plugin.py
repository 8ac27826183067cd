"""Any Optuna sampler as a plugin, by its class name: ``"optuna:TPESampler"``, ``"optuna:CmaEsSampler"``, ….

The sampler works in an in-memory study over the unit cube of the box (one ``FloatDistribution(0, 1)``
per parameter, named after it), minimising the fitness.  One generation is ``study.ask()`` ×
``popsize``; the fitnesses are told with ``study.tell`` in ask order, so a batch of candidates is
proposed before any of them is evaluated (Optuna's batch ask/tell; TPE's ``constant_liar``, on by
default since Optuna 5, penalises the batch's still-running trials so that its candidates do not crowd
together).  Partial last batch: the evaluated trials are told complete, the others ``FAIL`` (samplers
ignore failed trials, and no trial is left ``RUNNING``).

Not supported (a one-line error says why): ``BruteForceSampler`` (discrete spaces only), ``GridSampler``
(it ends the study with ``Study.stop``) and ``PartialFixedSampler`` (use a ``SubspaceProblem``).

Constraints (``constraints=True``, for the samplers that handle constraints: those that take a
``constraints_func``, TPE, NSGA-II, NSGA-III, GP): the problem's constraint values are set on each trial with
``Trial.set_constraint`` (keys ``"0"``, ``"1"``, … in the problem's ``constraint_names`` order) before it is
told; the sampler reads them from the trial (≤ 0 feasible, Optuna's convention; Optuna 5 replaced the
``constraints_func`` argument by this).

Options: ``popsize`` (the batch size), ``constraints`` and every constructor argument of the sampler class, passed
through unchanged (an unknown name is a one-line error listing the sampler's arguments).  Arguments
that are parameter values (``CmaEsSampler``'s ``x0``) are in the unit cube.  ``popsize`` ``None`` is
the sampler's own population where it has one (``CmaEsSampler``: its ``popsize`` or cma's
``4 + ⌊3 ln d⌋``; ``NSGAIISampler``/``NSGAIIISampler``: ``population_size``, default 50), else 8;
an explicit ``popsize`` also sets that population, unless it is given itself.  ``seed`` is the run's seed.

Checkpoints: the study (its storage holds every trial and the samplers' per-trial state) and the
sampler (its random generator) are pickled together; the genetic samplers' thread lock is replaced by
a new one when restored.  Restored, a sampler asks what the uninterrupted one would have, bit for bit
(``tests/test_integrations.py`` checks TPE, CMA-ES, NSGA-II, QMC and random search).

Dependencies: the ``optuna`` extra (``pip install 'hexapod-gym[optuna]'``: optuna, and ``cmaes`` for
``CmaEsSampler``); ``GPSampler`` also needs ``torch``.
"""

from __future__ import annotations

import importlib.util
import inspect
import io
import math
import pickle
import threading
from collections.abc import Mapping

import numpy as np

from .base import ConfiguredOptimizer, Optimizer, Option
from .integrations._deps import MissingDependency, install_hint, require

__all__ = ["OptunaOptimizer", "optuna_factory", "sampler_classes"]

#: Samplers that import a further package when they first sample (Optuna imports them lazily).
_NEEDS = {"CmaEsSampler": "cmaes", "GPSampler": "torch"}
#: Constructor arguments that hold the population size of a population-based sampler.
_POPULATION_ARG = {"CmaEsSampler": "popsize", "NSGAIISampler": "population_size", "NSGAIIISampler": "population_size"}
#: Samplers that cannot drive a continuous box through ask / tell, and why.
_UNSUPPORTED = {
    "BruteForceSampler": "it enumerates discrete distributions, and the parameters are continuous",
    "GridSampler": "it stops the study (Study.stop) when its grid is exhausted, which only works inside study.optimize",
    "PartialFixedSampler": "it wraps another sampler to fix some parameters; optimise a SubspaceProblem (or "
                           "HexapodProblem(parameters=…, fixed=…)) with that sampler instead",
}
#: Batch size of samplers without a population (assumed: the default popsize of the ``ng:`` plugins).
_DEFAULT_BATCH = 8

_LOCK_TYPES = (type(threading.Lock()), type(threading.RLock()))


def _optuna():
    return require("optuna", "optuna", "the optuna:<sampler> plugins")


def sampler_classes() -> dict[str, type]:
    """Every concrete sampler class of the installed ``optuna.samplers``, by name."""
    samplers = _optuna().samplers
    return {name: cls for name, cls in vars(samplers).items()
            if isinstance(cls, type) and issubclass(cls, samplers.BaseSampler) and not inspect.isabstract(cls)
            and not name.startswith("Base")}


def _sampler_class(name: str) -> type:
    classes = sampler_classes()
    if name in _UNSUPPORTED and name in classes:
        raise ValueError(f"optuna:{name} is not supported: {_UNSUPPORTED[name]}")
    if name not in classes:
        valid = sorted(n for n in classes if n not in _UNSUPPORTED)
        raise ValueError(f"optuna: unknown sampler {name!r}; valid: {', '.join(valid)}")
    return classes[name]


def _constructor_args(cls: type) -> list[str]:
    return [p for p in inspect.signature(cls).parameters if p not in ("self", "args", "kwargs")]


class _Pickler(pickle.Pickler):
    """Pickles thread locks as new locks (NSGA-II keeps one; a lock holds no state worth restoring)."""

    def reducer_override(self, obj):
        if isinstance(obj, _LOCK_TYPES[1]):
            return threading.RLock, ()
        if isinstance(obj, _LOCK_TYPES[0]):
            return threading.Lock, ()
        return NotImplemented


def _dumps(obj) -> bytes:
    buf = io.BytesIO()
    _Pickler(buf, protocol=pickle.HIGHEST_PROTOCOL).dump(obj)
    return buf.getvalue()


class OptunaOptimizer(Optimizer):
    """An Optuna sampler (``sampler`` = its class name in ``optuna.samplers``) behind ask / tell."""

    name = "optuna"
    budget_dependence = ""  # the budget only truncates the last generation
    libraries = ("optuna", "cmaes")
    options = {
        "sampler": Option("TPESampler", "class name in optuna.samplers", str),
        "popsize": Option(None, "trials asked per batch (None: the sampler's population, else 8)", int, 1,
                          allow_none=True),
        "constraints": Option(False, "give the sampler the problem's constraint values (Trial.set_constraint)",
                              bool),
    }
    _CONFIG = (*Optimizer._CONFIG, "_sampler_cls")

    @classmethod
    def validate_options(cls, options):
        own = {k: v for k, v in options.items() if k in cls.options}
        config = super().validate_options(own)
        sampler_cls = _sampler_class(config["sampler"])
        allowed = _constructor_args(sampler_cls)
        extra = {k: v for k, v in options.items() if k not in cls.options}
        if "seed" in extra:
            raise ValueError(f"optuna:{config['sampler']}: option 'seed' is set from the run's seed; pass seed= "
                             f"to minimize instead")
        unknown = [k for k in extra if k not in allowed]
        if unknown:
            raise ValueError(f"optuna:{config['sampler']}: unknown option(s) {', '.join(map(repr, unknown))}; valid: "
                             f"popsize, {', '.join(a for a in allowed if a != 'seed')}")
        if config["constraints"] and "constraints_func" not in allowed:
            takes = sorted(n for n, c in sampler_classes().items()
                           if n not in _UNSUPPORTED and "constraints_func" in _constructor_args(c))
            raise ValueError(f"optuna:{config['sampler']}: option 'constraints' needs a sampler that handles "
                             f"constraints; valid: {', '.join(takes)}")
        if config["constraints"] and "constraints_func" in extra:
            raise ValueError(f"optuna:{config['sampler']}: give option 'constraints' or 'constraints_func', not both")
        params = inspect.signature(sampler_cls).parameters
        for k, v in extra.items():  # an option whose default is a number or a bool takes one of those, or None
            default = params[k].default
            real = isinstance(v, (int, float, np.integer, np.floating)) and not isinstance(v, (bool, np.bool_))
            if v is not None and ((isinstance(default, bool) and not isinstance(v, bool)) or (
                    isinstance(default, (int, float)) and not isinstance(default, bool) and not real)):
                raise ValueError(f"optuna:{config['sampler']}: option {k!r} must be "
                                 f"{'True or False' if isinstance(default, bool) else 'a number'} (default "
                                 f"{default!r}), got {type(v).__name__} {v!r:.60}")
        required = [a for a in allowed if params[a].default is inspect.Parameter.empty and a not in extra]
        if required:
            raise ValueError(f"optuna:{config['sampler']}: option(s) {', '.join(required)} required")
        need = _NEEDS.get(config["sampler"])
        if need and importlib.util.find_spec(need) is None:
            raise MissingDependency(f"optuna:{config['sampler']} needs the package {need!r}: "
                                    + (install_hint("optuna") if need == "cmaes" else f"pip install {need}"))
        return {**config, **extra}

    def _population(self) -> int:
        """The batch size: ``popsize``, else the sampler's population, else :data:`_DEFAULT_BATCH`."""
        if self.config["popsize"] is not None:
            return self.config["popsize"]
        arg = _POPULATION_ARG.get(self.config["sampler"])
        if arg is None:
            return _DEFAULT_BATCH
        given = self.config.get(arg)
        if given is not None:
            return int(given)
        if arg == "popsize":  # CmaEsSampler's default: cma's 4 + ⌊3 ln d⌋
            return 4 + math.floor(3 * math.log(self.space.dim))
        return int(inspect.signature(self._sampler_cls).parameters[arg].default)

    def _setup(self) -> None:
        optuna = _optuna()
        self._sampler_cls = _sampler_class(self.config["sampler"])
        kwargs = {k: v for k, v in self.config.items() if k not in self.options}
        self.popsize = self._population()
        arg = _POPULATION_ARG.get(self.config["sampler"])
        if arg is not None and kwargs.get(arg) is None:
            kwargs[arg] = self.popsize
        if "seed" in _constructor_args(self._sampler_cls):
            kwargs["seed"] = self.seed
        self.constrained = self.config["constraints"]
        name = f"optuna:{self.config['sampler']}"
        if kwargs.get("x0") is not None:
            self._check_x0(name, kwargs["x0"])
        try:
            sampler = self._sampler_cls(**kwargs)
        except (TypeError, ValueError, AssertionError) as exc:  # the library's own check of an option
            raise ValueError(f"{name}: the sampler refuses the options {self.config!r:.200} "
                             f"({type(exc).__name__}: {str(exc).splitlines()[0] if str(exc) else 'no message'})"
                             ) from None
        verbosity = optuna.logging.get_verbosity()  # no "A new study created" line per run
        optuna.logging.set_verbosity(max(verbosity, optuna.logging.WARNING))
        try:
            study = optuna.create_study(storage=optuna.storages.InMemoryStorage(), sampler=sampler,
                                        direction="minimize")
        finally:
            optuna.logging.set_verbosity(verbosity)
        self._distributions = {n: optuna.distributions.FloatDistribution(0.0, 1.0) for n in self.space.names}
        self._study = study
        self._pending: list = []

    def _check_x0(self, name: str, x0) -> None:
        """``x0`` (a start point, as CmaEsSampler takes it): parameter name → a real number in the unit cube."""
        if not isinstance(x0, Mapping):
            raise ValueError(f"{name}: option 'x0' must map parameter names to values in [0, 1] (the unit cube), "
                             f"got {type(x0).__name__} {x0!r:.60}")
        unknown = [k for k in x0 if k not in self.space.names]
        if unknown:
            raise ValueError(f"{name}: option 'x0' names unknown parameter(s) {', '.join(map(repr, unknown))}; "
                             f"valid: {', '.join(self.space.names)}")
        for k, v in x0.items():
            if (isinstance(v, (bool, np.bool_)) or not isinstance(v, (int, float, np.integer, np.floating))
                    or not 0.0 <= float(v) <= 1.0):
                raise ValueError(f"{name}: option 'x0' value of {k!r} must be a number in [0, 1] (the unit cube), "
                                 f"got {v!r}")

    def _ask(self) -> np.ndarray:
        self._pending = [self._study.ask(self._distributions) for _ in range(self.popsize)]
        return np.array([[t.params[n] for n in self.space.names] for t in self._pending], dtype=float)

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        from optuna.trial import TrialState

        pending, self._pending = self._pending, []
        constraints = self.told_constraints.tolist() if self.constrained else None
        for j, (trial, f) in enumerate(zip(pending, fitnesses.tolist())):
            for key, value in enumerate(constraints[j] if constraints is not None else ()):
                trial.set_constraint(str(key), value)
            self._study.tell(trial, f)
        for trial in pending[len(units):]:
            self._study.tell(trial, state=TrialState.FAIL)

    @property
    def study(self):
        """The Optuna study (its trials, ``best_trial``, ``trials_dataframe()``); values in the unit cube."""
        return self._study

    def state_dict(self):
        state = {k: v for k, v in vars(self).items() if k not in self._CONFIG}
        return {"pickle": _dumps(state)}

    def load_state_dict(self, state):
        vars(self).update(pickle.loads(state["pickle"]))


def optuna_factory(sampler: str) -> ConfiguredOptimizer:
    """The factory of ``"optuna:<sampler>"``: :class:`OptunaOptimizer` with ``sampler`` preset."""
    _optuna()
    _sampler_class(sampler)
    factory = OptunaOptimizer.configure(sampler=sampler)
    factory.name = f"optuna:{sampler}"
    factory.options = OptunaOptimizer.options  # what callers (the CLI's --population) look up
    return factory
