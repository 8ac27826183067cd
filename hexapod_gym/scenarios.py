"""The scenario catalogue: named scenarios with their Gymnasium ids, the paper's optimisation set and its
54-scenario validation grid (paper §4.4, §5.2, §5.5; SPEC §4)."""

from __future__ import annotations

from dataclasses import dataclass

from .scenario import Scenario

__all__ = ["NamedScenario", "CATALOGUE", "GENERIC_ID", "PAPER_SET", "VALIDATION_GRID", "scenario_by_id", "scenario_by_name",
           "WeightedScenario"]

GENERIC_ID = "Szabadka3-v0"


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
        raise ValueError(f"unknown scenario id {env_id!r}; valid: {', '.join(_BY_ID)} (and {GENERIC_ID} with kwargs)") from None


def scenario_by_name(name: str) -> NamedScenario:
    try:
        return _BY_NAME[name]
    except KeyError:
        raise ValueError(f"unknown scenario name {name!r}; valid: {', '.join(_BY_NAME)}") from None
