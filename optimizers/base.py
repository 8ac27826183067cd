"""The one interface every optimiser plugin implements: ask / tell over the unit cube of a named box.

A plugin subclasses :class:`Optimizer`, declares its options as class-level :class:`Option` entries and
implements ``_setup`` (build the state), ``_ask`` (next batch, as points of the unit cube ``[0, 1]^d``)
and ``_tell`` (learn the fitness of a prefix of that batch).  The base class maps points between the unit
cube and the parameter box (:meth:`ParameterSpace.from_unit`), checks that asked points lie in the box and
that ``tell`` receives the last asked points in order, keeps the best point told, and snapshots the state
for checkpoints.  ``PSO.configure(popsize=120, generations=40)`` is a configured factory, like nevergrad's
``ConfPSO``: it validates the options at once and is called like the class, ``factory(space, seed, budget=…)``.

Partial batches: ``tell`` accepts any non-empty *prefix* of the last ``ask`` (``minimize`` truncates the
last generation to respect the budget exactly); each plugin documents what it does with a prefix.
"""

from __future__ import annotations

import math
import pickle
from abc import ABC, abstractmethod
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from typing import Any, ClassVar

import cloudpickle
import numpy as np

from .problem import ParameterSpace

__all__ = ["Option", "Optimizer", "ConfiguredOptimizer", "as_integer", "MAX_SEED"]

#: The largest seed: NumPy's legacy ``RandomState`` (which nevergrad seeds) takes seeds in [0, 2**32 − 1].
MAX_SEED = 2**32 - 1

#: Points asked outside [0, 1] by less than this (rounding in a plugin's arithmetic) are put on the bound;
#: anything further outside is a plugin bug and raises.
_UNIT_TOLERANCE = 1e-9


def as_integer(name: str, value, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int``, or a one-line ``ValueError`` naming ``name`` and the valid range.

    The one rule for the integer arguments of ``minimize`` and the executors (``seed``, ``budget``,
    ``n_workers``): an ``int`` or a NumPy integer; a bool, a float (even ``2.0``) or a string is refused,
    never rounded or parsed.
    """
    valid = f"({'-inf' if low is None else f'[{low}'}, {'inf)' if high is None else f'{high}]'}"
    valid = valid[1:] if low is not None else valid
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer in {valid}, got {value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer in {valid}, got {value!r}")
    return value


@dataclass(frozen=True)
class Option:
    """One option of a plugin: its default, its type and valid range, and what it means (with units).

    ``kind`` is ``int``, ``float``, ``bool`` or ``str``; ``low``/``high`` are inclusive bounds for numbers,
    ``choices`` the valid strings (empty: any string); ``allow_none`` admits ``None`` (meaning "the library's
    default" or "off").
    """

    default: Any
    doc: str
    kind: type = float
    low: float | None = None
    high: float | None = None
    choices: tuple[str, ...] = ()
    allow_none: bool = False

    def valid(self) -> str:
        """The valid values, in words, for error messages."""
        if self.kind is str:
            text = ("one of " + ", ".join(repr(c) for c in self.choices)) if self.choices else "a string"
        elif self.kind is bool:
            text = "True or False"
        else:
            noun = "an integer" if self.kind is int else "a number"
            lo = "-inf" if self.low is None else f"{self.low:g}"
            hi = "inf" if self.high is None else f"{self.high:g}"
            text = f"{noun} in [{lo}, {hi}]"
        return ("None or " + text) if self.allow_none else text

    def check(self, plugin: str, name: str, value):
        """``value`` converted to the option's type, or a one-line ``ValueError`` naming option and range."""
        if value is None and self.allow_none:
            return None
        bad = ValueError(f"{plugin}: option {name!r} must be {self.valid()}, got {value!r}")
        if self.kind is bool:
            if not isinstance(value, (bool, np.bool_)):
                raise bad
            return bool(value)
        if self.kind is str:
            if not isinstance(value, str) or (self.choices and value not in self.choices):
                raise bad
            return str(value)
        if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise bad
        if self.kind is int:
            if not math.isfinite(float(value)) or float(value) != int(value):
                raise bad
            value = int(value)
        else:
            value = float(value)
            if not math.isfinite(value):
                raise bad
        if (self.low is not None and value < self.low) or (self.high is not None and value > self.high):
            raise bad
        return value


class Optimizer(ABC):
    """Base of every optimiser plugin (ask / tell, nevergrad- and cma-style).

    Parameters
    ----------
    space:
        The named box to search (``problem.space``).
    seed:
        Seed of all the plugin's randomness; the same seed gives the same asks for the same tells.
    budget:
        The total number of evaluations the run will tell, if known (a hint: nevergrad uses it to choose
        its algorithm; the other plugins ignore it).
    **options:
        Plugin options, validated against the class's :attr:`options`.

    Class metadata: :attr:`name` (registry name), :attr:`options` (name → :class:`Option`),
    :attr:`deterministic` (same seed and same tells → same asks, bit for bit; ``minimize``'s resume relies on
    it), :attr:`libraries` (distributions whose versions are recorded with a run), :attr:`budget_dependence`
    (why the asks depend on the budget; empty: they do not, and a finished run can be extended).
    """

    name: ClassVar[str] = ""
    options: ClassVar[Mapping[str, Option]] = {}
    deterministic: ClassVar[bool] = True
    #: Why this plugin's asks depend on the run's budget; ``""``: they do not (same seed and tells, same asks
    #: whatever the budget), so ``minimize(..., resume=True, extend=True)`` can extend a run to a larger budget
    #: and continue exactly as a run started with it.  A plugin that does not say otherwise is assumed to.
    budget_dependence: ClassVar[str] = "it does not declare its asks independent of the budget (budget_dependence)"
    libraries: ClassVar[tuple[str, ...]] = ()
    #: Whether the plugin reads the problem's constraint values (``Problem.constraint_names``, ≤ 0 feasible):
    #: ``minimize`` then passes them to :meth:`tell` and refuses a problem without constraints.  A plugin may
    #: set it per instance from an option (``optuna:*``'s ``constraints``).
    constrained: bool = False

    #: Instance attributes that are configuration, not state (not part of :meth:`state_dict`).
    _CONFIG: ClassVar[tuple[str, ...]] = ("space", "seed", "budget", "config", "constrained", "told_constraints")

    def __init__(self, space: ParameterSpace, seed: int = 0, *, budget: int | None = None, **options):
        self.space = space
        self.seed = int(seed)
        self.budget = None if budget is None else int(budget)
        #: The validated options, every one present (defaults filled in).
        self.config: dict[str, Any] = self.validate_options(options)
        self.n_told = 0
        self.best_u: np.ndarray | None = None
        self.best_fitness = math.inf
        self._asked: np.ndarray | None = None
        self._setup()

    # -- what a plugin implements -------------------------------------------------------------------
    @abstractmethod
    def _setup(self) -> None:
        """Build the initial state from ``self.space``, ``self.seed``, ``self.config`` (and ``self.budget``)."""

    @abstractmethod
    def _ask(self) -> np.ndarray:
        """The next batch, an ``(n, dim)`` array of points in the unit cube, ``n ≥ 1``."""

    @abstractmethod
    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        """Learn the fitness of the first ``len(units)`` points of the last ``_ask`` (unit-cube points)."""

    def default_budget(self) -> int | None:
        """The budget implied by the options (e.g. PSO's ``popsize × generations``), or ``None``."""
        return None

    def stop(self) -> bool:
        """Whether the optimiser has nothing more to ask (``minimize`` then ends the run before its budget, as
        pycma's ``es.stop()``); the default: never."""
        return False

    def report(self) -> dict[str, Any]:
        """What the plugin reports about the run, JSON-able (``Result.extra``; e.g. two-step's CR table and
        phases); the default: nothing."""
        return {}

    # -- the public interface -----------------------------------------------------------------------
    @classmethod
    def validate_options(cls, options: Mapping[str, Any]) -> dict[str, Any]:
        """All options with defaults filled in; unknown names or bad values raise a one-line ``ValueError``."""
        unknown = [k for k in options if k not in cls.options]
        if unknown:
            valid = ", ".join(cls.options) or "none"
            raise ValueError(f"{cls.name}: unknown option(s) {', '.join(map(repr, unknown))}; valid options: {valid}")
        return {k: opt.check(cls.name, k, options.get(k, opt.default)) for k, opt in cls.options.items()}

    @classmethod
    def configure(cls, **options) -> ConfiguredOptimizer:
        """A factory with these options preset, validated now (like nevergrad's ``ConfPSO(popsize=…)``)."""
        return ConfiguredOptimizer(cls, options)

    def ask(self) -> list[np.ndarray]:
        """The next batch (a generation) of points to evaluate, in the parameter box, in order."""
        if self._asked is not None:
            raise RuntimeError(f"{self.name}: ask() called twice without tell() in between")
        units = np.atleast_2d(np.asarray(self._ask(), dtype=float))
        if units.ndim != 2 or units.shape[1] != self.space.dim or len(units) == 0:
            raise RuntimeError(f"{self.name}: _ask() must return an (n ≥ 1, {self.space.dim}) array, got {units.shape}")
        if np.any(units < -_UNIT_TOLERANCE) or np.any(units > 1 + _UNIT_TOLERANCE) or not np.all(np.isfinite(units)):
            raise RuntimeError(f"{self.name}: asked a point outside the unit cube (a plugin bug)")
        self._asked = np.clip(units, 0.0, 1.0)
        return [np.clip(self.space.from_unit(u), self.space.lower, self.space.upper) for u in self._asked]

    def tell(self, xs: Sequence[np.ndarray], fitnesses: Sequence[float], constraints=None) -> None:
        """Learn the fitness of the last asked points; ``xs`` must be those points in order, or a prefix.

        ``constraints``: a constrained plugin's (:attr:`constrained`) ``len(xs)`` × m finite constraint values
        (≤ 0 feasible), which its ``_tell`` reads as ``self.told_constraints``; others take none."""
        if self._asked is None:
            raise RuntimeError(f"{self.name}: tell() without a preceding ask()")
        expected = [np.clip(self.space.from_unit(u), self.space.lower, self.space.upper) for u in self._asked]
        f = self._checked_tell(xs, fitnesses, expected)
        n = len(f)
        G = self._checked_constraints(n, constraints)
        units, self._asked = self._asked[:n], None
        i = int(np.argmin(f))
        if f[i] < self.best_fitness:
            self.best_fitness, self.best_u = float(f[i]), units[i].copy()
        self.n_told += n
        if not self.constrained:
            self._tell(units, f)
            return
        self.told_constraints = G
        try:
            self._tell(units, f)
        finally:
            self.told_constraints = None

    def _checked_tell(self, xs: Sequence[np.ndarray], fitnesses: Sequence[float],
                      expected: Sequence[np.ndarray]) -> np.ndarray:
        """The protocol's rule for a ``tell``: ``xs`` are the last asked points ``expected``, in order, or a
        prefix, with one finite fitness each; returns the fitnesses as an array."""
        n = len(xs)
        if n == 0 or n > len(expected) or len(fitnesses) != n:
            raise ValueError(f"{self.name}: tell() needs 1..{len(expected)} points and as many fitnesses, "
                             f"got {n} points and {len(fitnesses)} fitnesses")
        if not all(np.array_equal(np.asarray(x, float), e) for x, e in zip(xs, expected)):
            raise ValueError(f"{self.name}: tell() expects the points of the last ask(), in order")
        f = np.asarray(fitnesses, dtype=float)
        if not np.all(np.isfinite(f)):
            raise ValueError(f"{self.name}: fitnesses must be finite")
        return f

    def _checked_constraints(self, n: int, constraints) -> np.ndarray | None:
        """A constrained plugin's ``n`` rows of finite constraint values as an array; ``None`` for a plugin that
        does not read constraints (and was given none)."""
        if not self.constrained:
            if constraints is not None:
                raise ValueError(f"{self.name}: this optimiser does not read constraints; tell() takes none")
            return None
        G = np.asarray(constraints if constraints is not None else np.empty((0, 0)), dtype=float)
        if constraints is None or G.ndim != 2 or len(G) != n or G.shape[1] == 0 or not np.all(np.isfinite(G)):
            raise ValueError(f"{self.name}: a constrained optimiser's tell() needs {n} rows of finite constraint "
                             f"values (one column per constraint), got "
                             f"{'none' if constraints is None else f'shape {G.shape}'}")
        return G

    def recommend(self) -> np.ndarray:
        """The best point told so far (in the parameter box)."""
        if self.best_u is None:
            raise RuntimeError(f"{self.name}: nothing has been told yet")
        return np.clip(self.space.from_unit(self.best_u), self.space.lower, self.space.upper)

    def state_dict(self) -> dict[str, Any]:
        """A snapshot of the whole state (RNGs included), independent of this object.

        Serialisable with ``cloudpickle`` (what the run store uses: pymoo's operators are closures, which
        the standard ``pickle`` cannot write); loadable with the standard ``pickle``.
        """
        state = {k: v for k, v in vars(self).items() if k not in self._CONFIG}
        return pickle.loads(cloudpickle.dumps(state))

    def load_state_dict(self, state: Mapping[str, Any]) -> None:
        """Restore a :meth:`state_dict` snapshot taken from an optimiser of the same configuration."""
        vars(self).update(pickle.loads(cloudpickle.dumps(dict(state))))

    def __repr__(self) -> str:
        opts = ", ".join(f"{k}={v!r}" for k, v in self.config.items())
        return f"{type(self).__name__}(dim={self.space.dim}, seed={self.seed}, {opts})"


class ConfiguredOptimizer:
    """An optimiser class with preset options; call it like the class: ``factory(space, seed, budget=…)``."""

    def __init__(self, cls: type[Optimizer], options: Mapping[str, Any]):
        cls.validate_options(options)
        self.cls = cls
        self.preset = dict(options)
        self.name = cls.name

    def __call__(self, space: ParameterSpace, seed: int = 0, *, budget: int | None = None, **options) -> Optimizer:
        return self.cls(space, seed, budget=budget, **{**self.preset, **options})

    def __repr__(self) -> str:
        return f"{self.cls.__name__}.configure({', '.join(f'{k}={v!r}' for k, v in self.preset.items())})"
