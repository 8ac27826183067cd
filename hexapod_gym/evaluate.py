"""``evaluate``: one morphology on a weighted set of scenarios → objectives, fitness and multi-scenario fitness."""

from __future__ import annotations

import math
import reprlib
from collections.abc import Iterable
from dataclasses import dataclass, field
from numbers import Real

from .constants import DEFAULT_CONSTANTS
from .fitness import Settings, normalised_terms, reference_objectives, scenario_fitness
from .morphology import Morphology
from .morphology_io import parse_number
from .objectives import Objectives, objectives_from_trace
from .scenario import Scenario
from .scenarios import PAPER_SET, NamedScenario, WeightedScenario, scenario_by_id, scenario_by_name
from .simulation import simulate
from .trace import Trace

__all__ = ["evaluate", "EvaluationResult", "as_weighted_scenarios", "scenario_set", "flags_of"]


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
            raise ValueError(f"cannot read {item!r} as a scenario (give a Scenario, a name, an id or a pair with a weight)")
        _check_weight(ws.name, ws.weight)
        out.append(ws)
    names = [w.name for w in out]
    if len(set(names)) != len(names):
        raise ValueError(f"scenario names must be unique, got {names}")
    if not out:
        raise ValueError("at least one scenario is needed")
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
            kv = dict(part.split("=", 1) for part in spec.split(","))
        except ValueError:
            raise ValueError(f"custom scenario {spec!r}: write key=value pairs separated by commas") from None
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
                values[k] = parse_number(v, k)
            except ValueError:
                raise ValueError(f"custom scenario {spec!r}: {k} must be a finite decimal number, got {v!r}") from None
        weight = values.pop("weight", 1.0)
        sc = Scenario(**values)
        items.append((sc, weight))
    return as_weighted_scenarios(items)


def _auto_name(s: Scenario) -> str:
    parts = ["flat" if s.slope_deg == 0 else (f"uphill{s.slope_deg:g}" if s.slope_deg > 0 else f"downhill{-s.slope_deg:g}")]
    if s.payload_kg:
        parts.append(f"payload{s.payload_kg:g}kg")
    if s.friction != DEFAULT_CONSTANTS.friction.foot_ground:
        parts.append(f"mu{s.friction:g}")
    if s.gait != "ripple":
        parts.append(s.gait)
    return "-".join(parts)


def flags_of(obj: Objectives) -> tuple[str, ...]:
    """What went wrong in one scenario, for the history and the store."""
    out = []
    if obj.fell:
        out.append("fall")
    if obj.diverged:
        out.append("diverged")
    if obj.dexterity > 0:
        out.append("ik_failure")
    if obj.no_progress:
        out.append("no_progress")
    return tuple(out)


@dataclass
class EvaluationResult:
    """Per-scenario objectives and fitness of one morphology, and the multi-scenario fitness (Eq. 13)."""

    morphology: Morphology
    settings: Settings
    scenarios: tuple[WeightedScenario, ...]
    objectives: dict[str, Objectives]
    references: dict[str, Objectives]
    fitness: dict[str, float]
    multi_fitness: float
    traces: dict[str, Trace] = field(default_factory=dict)

    @property
    def flags(self) -> dict[str, tuple[str, ...]]:
        return {name: flags_of(obj) for name, obj in self.objectives.items()}

    def terms(self, name: str) -> dict[str, float]:
        """The weighted, normalised terms of Eq. 12 in scenario ``name`` (completed runs only)."""
        return normalised_terms(self.objectives[name], self.references[name], self.settings)

    def to_frame(self):
        """One tidy row per scenario: scenario, weight, every objective, the normalised terms, fitness."""
        import pandas as pd

        rows = []
        for ws in self.scenarios:
            obj = self.objectives[ws.name]
            row = dict(scenario=ws.name, slope_deg=ws.scenario.slope_deg, payload_kg=ws.scenario.payload_kg,
                       friction=ws.scenario.friction, gait=ws.scenario.gait, weight=ws.weight)
            row.update(obj.as_dict())
            if not (obj.fell or obj.diverged):
                row.update({f"{k}_term": v for k, v in self.terms(ws.name).items()})
            row["fitness"] = self.fitness[ws.name]
            row["flags"] = ",".join(flags_of(obj))
            rows.append(row)
        return pd.DataFrame(rows)

    def flat_record(self) -> dict[str, float]:
        """``"<scenario>.<objective>"`` → value, plus ``"<scenario>.fitness"`` (for optimiser histories)."""
        rec = {}
        for ws in self.scenarios:
            obj = self.objectives[ws.name]
            for key in ("energy", "cost_of_transport", "mass", "dexterity", "translation", "rotation",
                        "vibration", "torque", "displacement", "speed"):
                rec[f"{ws.name}.{key}"] = float(getattr(obj, key))
            rec[f"{ws.name}.fitness"] = self.fitness[ws.name]
        return rec


def evaluate(morphology=None, scenarios=PAPER_SET, settings: Settings = Settings(), *,
             return_traces: bool = False) -> EvaluationResult:
    """Simulate ``morphology`` on each scenario and score it (paper Eq. 2–13).

    ``morphology``: a ``Morphology``, a mapping of parameter names (subset), a 19-vector or ``None`` (the
    initial structure).  ``scenarios``: default the paper's Eq. 13 set; see :func:`as_weighted_scenarios`.
    """
    if not isinstance(settings, Settings):
        raise ValueError(f"settings must be a hexapod_gym.Settings, got {type(settings).__name__} {settings!r}")
    if not isinstance(return_traces, bool):
        raise ValueError(f"return_traces must be True or False, got {return_traces!r}")
    m = Morphology.coerce(morphology)
    weighted = as_weighted_scenarios(scenarios)
    objectives, references, fitness, traces = {}, {}, {}, {}
    for ws in weighted:
        ref = reference_objectives(ws.scenario, settings)  # first: it raises if the scenario cannot normalise
        trace = simulate(m, ws.scenario, **settings.simulation_kwargs())
        obj = objectives_from_trace(trace, **settings.objective_kwargs())
        objectives[ws.name], references[ws.name] = obj, ref
        fitness[ws.name] = scenario_fitness(obj, ref, settings)
        if return_traces:
            traces[ws.name] = trace
    multi = float(sum(ws.weight * fitness[ws.name] for ws in weighted))
    return EvaluationResult(m, settings, weighted, objectives, references, fitness, multi, traces)
