"""The scenario catalogue: named scenarios with their Gymnasium ids, the paper's optimisation set and its
54-scenario validation grid (paper §4.4, §5.2, §5.5)."""

from __future__ import annotations

import math
import reprlib
from collections.abc import Iterable
from dataclasses import dataclass
from numbers import Real

from ._validate import parse_real
from .constants import DEFAULT_CONSTANTS
from .scenario import Scenario

__all__ = ["NamedScenario", "CATALOGUE", "GENERIC_ID", "FIXED_BY_ID", "PAPER_SET", "VALIDATION_GRID",
           "scenario_by_id", "scenario_by_name", "named_env_kwargs", "WeightedScenario", "as_weighted_scenarios",
           "scenario_set"]

GENERIC_ID = "Szabadka3-v0"
#: What a named id fixes (its name says it): an environment of a named id refuses these arguments.
FIXED_BY_ID = ("slope_deg", "payload_kg", "gait")


@dataclass(frozen=True)
class NamedScenario:
    name: str  #: short name used in tables and history columns, e.g. ``uphill30``
    env_id: str  #: registered Gymnasium id
    scenario: Scenario


def _catalogue() -> tuple[NamedScenario, ...]:
    out = [NamedScenario("flat", "Szabadka3-Flat-v0", Scenario())]
    for deg in (15, 30, 40):
        out.append(NamedScenario(f"uphill{deg}", f"Szabadka3-Uphill{deg}-v0", Scenario(slope_deg=deg)))
    for deg in (15, 30, 40):
        out.append(NamedScenario(f"downhill{deg}", f"Szabadka3-Downhill{deg}-v0", Scenario(slope_deg=-deg)))
    for kg in (0.5, 1.0, 1.5, 2.0, 2.5):
        out.append(NamedScenario(f"payload{kg:.1f}kg", f"Szabadka3-Payload{kg:.1f}kg-v0", Scenario(payload_kg=kg)))
    return tuple(out)


#: Every named, registered scenario (the generic ``Szabadka3-v0`` takes its scenario as kwargs).
CATALOGUE: tuple[NamedScenario, ...] = _catalogue()
_BY_ID = {s.env_id: s for s in CATALOGUE}
_BY_NAME = {s.name: s for s in CATALOGUE}


@dataclass(frozen=True)
class WeightedScenario:
    name: str
    scenario: Scenario
    weight: float


#: The paper's optimisation set, Eq. 13: 2·flat + Uphill30 + Downhill30.
PAPER_SET: tuple[WeightedScenario, ...] = (
    WeightedScenario("flat", _BY_NAME["flat"].scenario, 2.0),
    WeightedScenario("uphill30", _BY_NAME["uphill30"].scenario, 1.0),
    WeightedScenario("downhill30", _BY_NAME["downhill30"].scenario, 1.0),
)

#: The paper's validation grid (§5.5): slopes −40…40° step 10° × payloads 0…2.5 kg step 0.5 kg = 54.
VALIDATION_GRID: tuple[Scenario, ...] = tuple(
    Scenario(slope_deg=float(slope), payload_kg=round(0.5 * k, 1)) for slope in range(-40, 41, 10) for k in range(6)
)


def scenario_by_id(env_id: str) -> NamedScenario:
    """The catalogue entry of a registered id (with or without the ``hexapod_gym:`` prefix)."""
    key = env_id.split(":", 1)[-1]
    try:
        return _BY_ID[key]
    except KeyError:
        raise ValueError(f"unknown scenario id {env_id!r}; valid: {', '.join(_BY_ID)} "
                         f"(and {GENERIC_ID} with kwargs)") from None


def named_env_kwargs(env_id: str, kwargs: dict, generic_id: str = GENERIC_ID, scenario_id: str | None = None) -> dict:
    """The environment arguments of the named id ``env_id``: ``kwargs`` with its scenario's slope, payload and gait
    (and its friction unless given); ``scenario_id``: the catalogue id of that scenario (default ``env_id``).  The
    id fixes the first three (its name says them): giving one of them is an error that points to the id
    ``generic_id``, which takes any scenario."""
    clash = [k for k in FIXED_BY_ID if k in kwargs]
    if clash:
        raise ValueError(f"{env_id} fixes {', '.join(clash)}; for another scenario use "
                         f"gym.make({generic_id!r}, slope_deg=…, payload_kg=…, gait=…)")
    sc = scenario_by_id(env_id if scenario_id is None else scenario_id).scenario
    return {"friction": sc.friction, **kwargs, "slope_deg": sc.slope_deg, "payload_kg": sc.payload_kg,
            "gait": sc.gait}


def scenario_by_name(name: str) -> NamedScenario:
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown scenario name {name!r}; valid: {', '.join(_BY_NAME)}") from None


# ---------------------------------------------------------------------------------------------- parsing
def as_weighted_scenarios(scenarios) -> tuple[WeightedScenario, ...]:
    """Normalise the accepted scenario specs to ``WeightedScenario``s with unique names.

    Accepted items: ``WeightedScenario``; ``NamedScenario`` or ``Scenario`` (weight 1); a catalogue name
    (``"uphill30"``) or Gymnasium id (``"Szabadka3-Uphill30-v0"``); a ``(spec, weight)`` pair of those.
    """
    if isinstance(scenarios, (Scenario, WeightedScenario, NamedScenario, str)):
        scenarios = [scenarios]
    if not isinstance(scenarios, Iterable):
        raise ValueError(f"scenarios must be a scenario, a name, an id or a sequence of them, got "
                         f"{type(scenarios).__name__} {scenarios!r}")
    out: list[WeightedScenario] = []
    for item in scenarios:
        weight = 1.0
        if isinstance(item, tuple) and len(item) == 2 and not isinstance(item, WeightedScenario):
            item, weight = item
            _check_weight(item, weight)
        if isinstance(item, WeightedScenario):
            ws = item if weight == 1.0 else WeightedScenario(item.name, item.scenario, item.weight * weight)
        elif isinstance(item, NamedScenario):
            ws = WeightedScenario(item.name, item.scenario, float(weight))
        elif isinstance(item, Scenario):
            ws = WeightedScenario(_auto_name(item), item, float(weight))
        elif isinstance(item, str):
            named = scenario_by_id(item) if item.startswith(("Szabadka3", "hexapod_gym:")) else scenario_by_name(item)
            ws = WeightedScenario(named.name, named.scenario, float(weight))
        else:
            raise ValueError(f"cannot read {item!r} as a scenario "
                             "(give a Scenario, a name, an id or a pair with a weight)")
        _check_weight(ws.name, ws.weight)
        out.append(ws)
    names = [w.name for w in out]
    if len(set(names)) != len(names):
        raise ValueError(f"scenario names must be unique, got {names}")
    if not out:
        raise ValueError("at least one scenario is needed")
    if not any(ws.weight > 0 for ws in out):
        raise ValueError(f"every scenario weight is 0 ({', '.join(w.name for w in out)}); the fitness would be 0 for "
                         f"every design: give at least one scenario a weight > 0")
    return tuple(out)


def _check_weight(name, weight) -> None:
    """A scenario weight is a real number (not a string, not a bool: neither is converted), finite, ≥ 0."""
    label = name if isinstance(name, str) else getattr(name, "name", None) or getattr(name, "label", repr(name))
    if isinstance(weight, bool) or not isinstance(weight, Real):
        raise ValueError(f"scenario weight of {label!r} must be a finite number ≥ 0, got "
                         f"{type(weight).__name__} {weight!r}")
    try:
        finite = math.isfinite(weight)
    except OverflowError:  # an int beyond the float range
        finite = False
    if not (finite and weight >= 0):
        raise ValueError(f"scenario weight of {label!r} must be a finite number ≥ 0, got {reprlib.repr(weight)}")


def scenario_set(specs) -> tuple[WeightedScenario, ...]:
    """Scenarios from command-line words: names, Gymnasium ids, or ``slope_deg=20,payload_kg=1[,weight=2]``.

    No words: the paper's Eq. 13 set.
    """
    if not specs:
        return PAPER_SET
    items = []
    for spec in specs:
        if "=" not in spec:
            items.append(spec)
            continue
        try:
            pairs = [part.split("=", 1) for part in spec.split(",")]
            kv = dict(pairs)
        except ValueError:
            raise ValueError(f"custom scenario {spec!r}: write key=value pairs separated by commas") from None
        if len(kv) != len(pairs):
            twice = next(k for i, (k, _) in enumerate(pairs) if k in dict(pairs[:i]))
            raise ValueError(f"custom scenario {spec!r}: {twice!r} is given twice (each key may appear once)")
        keys = ("slope_deg", "payload_kg", "friction", "gait", "weight")
        unknown = [k for k in kv if k not in keys]
        if unknown:
            raise ValueError(f"custom scenario {spec!r}: unknown key {unknown[0]!r}; valid keys are {', '.join(keys)}")
        values = {}
        for k, v in kv.items():
            if k == "gait":
                values[k] = v
                continue
            try:
                values[k] = parse_real(k, v)
            except ValueError:
                raise ValueError(f"custom scenario {spec!r}: {k} must be a finite decimal number, got {v!r}") from None
        weight = values.pop("weight", 1.0)
        sc = Scenario(**values)
        items.append((sc, weight))
    return as_weighted_scenarios(items)


def _auto_name(s: Scenario) -> str:
    parts = ["flat" if s.slope_deg == 0
             else (f"uphill{s.slope_deg:g}" if s.slope_deg > 0 else f"downhill{-s.slope_deg:g}")]
    if s.payload_kg:
        parts.append(f"payload{s.payload_kg:g}kg")
    if s.friction != DEFAULT_CONSTANTS.friction.foot_ground:
        parts.append(f"mu{s.friction:g}")
    if s.gait != "ripple":
        parts.append(s.gait)
    return "-".join(parts)
