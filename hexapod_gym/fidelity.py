"""Named fidelity levels of the hexapod problem: how finely one evaluation simulates.

A level fixes four things: MuJoCo's integrator, the physics step, the measured gait cycles and the weighted
scenario set.  :data:`FIDELITIES` is the one table of them, each entry with the reason it exists;
``benchmarks/fidelity_levels.py`` measures each candidate's deviation from a 0.125 ms ``implicitfast`` reference,
its rank correlation with it and its cost (``benchmarks/reference/fidelity/report.md``), and the levels are chosen
from that table.  The default, ``"converged"``, is the problem's default settings.

A level changes the simulation, so it changes the normalisation too: the initial structure is simulated at the same
level and scores 12 at every level, and a level's fitness is comparable with another level's only through that
table.  The cost of one evaluation is counted in simulated physics steps (``Trace.physics_steps``), the same on any
host; a design that falls stops early and costs less.
"""

from __future__ import annotations

from dataclasses import dataclass, replace

from .constants import DEFAULT_CONSTANTS
from .fitness import EvaluationSettings
from .scenarios import PAPER_SET, WeightedScenario, as_weighted_scenarios

__all__ = ["Fidelity", "FIDELITIES", "DEFAULT_FIDELITY", "fidelity_level", "FLAT_AS_SET"]

#: Flat ground alone, weighted by the paper set's total weight (4): the initial structure scores 12, as on the set.
FLAT_AS_SET: tuple[WeightedScenario, ...] = (
    WeightedScenario("flat", PAPER_SET[0].scenario, sum(ws.weight for ws in PAPER_SET)),)


@dataclass(frozen=True)
class Fidelity:
    """One fidelity level: ``integrator`` (a MuJoCo integrator's name), ``timestep`` [s], ``measured_cycles`` and the
    weighted ``scenarios``; ``reason``: why it is a level (its measured deviation, correlation and cost)."""

    name: str
    integrator: str
    timestep: float
    measured_cycles: int
    scenarios: tuple[WeightedScenario, ...] = PAPER_SET
    reason: str = ""

    def __post_init__(self) -> None:
        object.__setattr__(self, "scenarios", as_weighted_scenarios(self.scenarios))
        self.constants()  # the integrator and the step checked here (SimulationConstants), not at the first run
        EvaluationSettings(measured_cycles=self.measured_cycles)

    def constants(self, base=DEFAULT_CONSTANTS):
        """``base`` with this level's integrator and physics step."""
        return replace(base, simulation=replace(base.simulation, integrator=self.integrator, timestep=self.timestep))

    def settings(self, base: EvaluationSettings = EvaluationSettings()) -> EvaluationSettings:
        """``base`` at this level: its measured cycles, integrator and step.  A value of ``base`` that differs from
        both the default and this level's is a conflict, a ``ValueError`` naming it (never resolved silently)."""
        sim, default = base.constants.simulation, DEFAULT_CONSTANTS.simulation
        for label, given, own, usual in (
                ("measured_cycles", base.measured_cycles, self.measured_cycles, None),
                ("constants.simulation.integrator", sim.integrator, self.integrator, default.integrator),
                ("constants.simulation.timestep", sim.timestep, self.timestep, default.timestep)):
            if given not in (usual, own):
                raise ValueError(f"fidelity {self.name!r} sets {label}={own!r}; the settings' {label}={given!r} "
                                 f"conflicts with it (give one of them)")
        return replace(base, measured_cycles=self.measured_cycles, constants=self.constants(base.constants))

    def describe(self) -> dict:
        return dict(name=self.name, integrator=self.integrator, timestep_ms=self.timestep * 1e3,
                    measured_cycles=self.measured_cycles,
                    scenarios={ws.name: ws.weight for ws in self.scenarios})


#: The named levels, finest first.  The numbers quoted are those of ``benchmarks/reference/fidelity/report.md``
#: (30 designs, Eq. 13, against ``implicitfast`` at 0.125 ms).
FIDELITIES: dict[str, Fidelity] = {f.name: f for f in (
    Fidelity("converged", "implicitfast", 0.0005, 3, PAPER_SET,
             "the protocol's own settings (SimulationConstants: the step chosen by convergence, the paper's 3 "
             "measured cycles, Eq. 13's set): median deviation 0.059, ρ 0.991 over all designs, 0.667 over the good "
             "ones; 27,900 physics steps"),
    Fidelity("medium", "implicitfast", 0.0005, 1, PAPER_SET,
             "the cheapest candidate as close to the reference as the converged level: one measured cycle, median "
             "deviation 0.062, ρ 0.993 over all designs, 0.762 over the good ones; 14,700 physics steps (0.53×)"),
    Fidelity("low", "discrete", 0.002, 1, FLAT_AS_SET,
             "the cheapest candidate that still ranks all designs with ρ ≥ 0.9 (0.909; median deviation 0.654), for "
             "screening only: over the good designs its ρ is −0.071; 1,225 physics steps (0.044×)"),
)}

#: The level ``HexapodProblem`` evaluates at when none is named (its default settings).
DEFAULT_FIDELITY = "converged"


def fidelity_level(level) -> Fidelity:
    """The :class:`Fidelity` named ``level`` (a key of :data:`FIDELITIES`), or ``level`` itself if it is one."""
    if isinstance(level, Fidelity):
        return level
    if isinstance(level, str) and level in FIDELITIES:
        return FIDELITIES[level]
    raise ValueError(f"fidelity {level!r} is unknown; valid: {', '.join(map(repr, FIDELITIES))} (or a Fidelity)")
