"""``evaluate``: one morphology on a weighted set of scenarios → objectives, fitness and multi-scenario fitness."""

from __future__ import annotations

from dataclasses import dataclass, field

from .fitness import EvaluationSettings, ScenarioResult, normalised_terms, score_scenario, weighted_fitness
from .morphology import Morphology
from .objectives import Objectives, flags_of, flags_text, qualified_flags
from .scenarios import PAPER_SET, WeightedScenario, as_weighted_scenarios
from .trace import Trace

__all__ = ["evaluate", "ScenarioSetResult"]


@dataclass
class ScenarioSetResult:
    """Per-scenario objectives and fitness of one morphology, and the multi-scenario fitness (Eq. 13)."""

    morphology: Morphology
    settings: EvaluationSettings
    scenarios: tuple[WeightedScenario, ...]
    objectives: dict[str, Objectives]
    references: dict[str, Objectives]
    fitness: dict[str, float]
    multi_fitness: float
    traces: dict[str, Trace] = field(default_factory=dict)

    @property
    def flags(self) -> dict[str, tuple[str, ...]]:
        """Each scenario's flag words (``hexapod_gym.objectives.FLAGS``)."""
        return {name: flags_of(obj) for name, obj in self.objectives.items()}

    @property
    def qualified_flags(self) -> tuple[str, ...]:
        """Every scenario's flags as ``"<scenario>:<flag>"``, in the set's order (an optimiser history's form)."""
        return tuple(f for ws in self.scenarios for f in qualified_flags(ws.name, flags_of(self.objectives[ws.name])))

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
            row["flags"] = flags_text(flags_of(obj))  # the one text form of flags (history files, tables)
            rows.append(row)
        return pd.DataFrame(rows)

    def flat_record(self) -> dict[str, float]:
        """``"<scenario>.<objective>"`` → value, plus ``"<scenario>.fitness"`` (for optimiser histories)."""
        rec = {}
        for ws in self.scenarios:
            rec.update(self.result(ws.name).record(ws.name))
        return rec

    def result(self, name: str) -> ScenarioResult:
        """Scenario ``name``'s objectives, reference, fitness (and trace, if kept) as one ``ScenarioResult``."""
        return ScenarioResult(self.objectives[name], self.references[name], self.fitness[name],
                              self.traces.get(name))


def evaluate(morphology=None, scenarios=PAPER_SET, settings: EvaluationSettings = EvaluationSettings(), *,
             return_traces: bool = False) -> ScenarioSetResult:
    """Simulate ``morphology`` on each scenario and score it (paper Eq. 2–13).

    ``morphology``: a ``Morphology``, a mapping of parameter names (subset), a 19-vector or ``None`` (the
    initial structure).  ``scenarios``: default the paper's Eq. 13 set; see :func:`as_weighted_scenarios`.
    """
    if not isinstance(settings, EvaluationSettings):
        raise ValueError(f"settings must be a hexapod_gym.EvaluationSettings, got {type(settings).__name__} "
                         f"{settings!r}")
    if not isinstance(return_traces, bool):
        raise ValueError(f"return_traces must be True or False, got {return_traces!r}")
    m = Morphology.coerce(morphology)
    weighted = as_weighted_scenarios(scenarios)
    results = {ws.name: score_scenario(m, ws.scenario, settings, keep_trace=return_traces) for ws in weighted}
    fitness = {name: r.fitness for name, r in results.items()}
    return ScenarioSetResult(m, settings, weighted, {name: r.objectives for name, r in results.items()},
                            {name: r.reference for name, r in results.items()}, fitness,
                            weighted_fitness(weighted, fitness),
                            {name: r.trace for name, r in results.items()} if return_traces else {})
