"""Fitness (paper Eq. 11–13): objectives normalised by the initial structure, weighted, summed.

Per scenario (Eq. 12, generalised to Eq. 11)::

    f = Σ_o  w_o · f_o / f_o⁰   +   w_d · f_d

over the objectives ``o`` with a weight (default Eq. 12: energy, rotation, torque, each 1), where ``f_o⁰``
is the value of the initial structure (``parameters.csv`` "initial") in the *same scenario with the same
settings*; the dexterity penalty ``f_d`` is not normalised (paper §5.2).  So the initial structure scores
exactly 3 per scenario where it reaches and follows every commanded foot position (``f_d = 0``, as on the
paper's three optimisation scenarios).  Multi-scenario (Eq. 13): ``Σ_s W_s·f_s``; for the paper's set
2·flat + Uphill30 + Downhill30, 12 for the initial structure.

A run that fails scores ``fall_penalty·(2 − c)`` in that scenario, at least ``fall_penalty`` (default 10, the
magnitude of the dexterity penalty) and at most twice that: a fall or a divergence with ``c`` the completed
fraction of the measured window (earlier falls score worse), a completed run that does not walk
(progress below ``min_progress`` of the commanded distance, see ``objectives.MIN_PROGRESS``) with ``c`` its
progress over ``min_progress`` (sliding back scores worst).  Sliding or standing is thus scored like
falling, never better than walking.  (A completed walk can still score above the penalty if its terms are
huge — a stride of millimetres costs a great deal of energy per metre — but not within the paper's search
box, whose strides are 45–50 mm.)

The normalisation constants are computed (never typed in) by simulating the initial structure; they are
cached per process under a key of everything that changes them: the scenario, the simulation settings and
the physical constants (not the weights, which do not enter the objectives).
"""

from __future__ import annotations

import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, field, fields, replace

from ._validate import integer, real
from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .electromechanics import DRIVERS
from .morphology import Morphology
from .objectives import (
    DEFAULT_TORQUE_UNITS,
    DEXTERITY_COUNTS,
    DEXTERITY_PENALTY,
    MIN_DISPLACEMENT_M,
    MIN_PROGRESS,
    OBJECTIVE_NAMES,
    ROTATION_REFERENCES,
    Objectives,
    check_torque_units,
    objectives_from_trace,
    qualified_flags,
)
from .scenario import Scenario
from .simulation import simulate
from .trace import Trace

__all__ = ["EvaluationSettings", "EQ12_WEIGHTS", "MAX_MEASURED_CYCLES", "MAX_CYCLE_PERIOD_S",
           "reference_objectives",
           "scenario_fitness", "normalised_terms", "weighted_terms", "clear_reference_cache", "ScenarioResult",
           "RECORDED_OBJECTIVES", "trace_objectives",
           "scenario_objectives", "score_trace", "score_scenario", "weighted_fitness"]

#: The objective weights of the paper's Eq. 12.
EQ12_WEIGHTS: dict[str, float] = {"energy": 1.0, "dexterity": 1.0, "rotation": 1.0, "torque": 1.0}


#: Upper bound of ``measured_cycles``.  A simulation pre-allocates its records (the physics-rate drive record is
#: most of it): about 1.1 MB per measured cycle and process (peak RSS of ``simulate``, 1 against 41 cycles),
#: so 100 cycles hold ≈ 115 MB per worker, against the paper's 3; far more is a typo, not a protocol
#: (100 000 cycles would need ≈ 110 GB).
MAX_MEASURED_CYCLES = 100
#: The longest gait cycle an evaluation takes [s].  The protocol's is 1.10 s (``PhysicalConstants.cycle_period_s``)
#: and a simulation holds about 1 MB per simulated second (1.1 MB per cycle, above), so 10 s cycles hold ≈ 50 MB
#: per scenario with the three cycles and the settling; a period of minutes is a typo (1100 s: ≈ 5 GB, a NumPy
#: allocation failure instead of a result).
MAX_CYCLE_PERIOD_S = 10.0


def _weights_tuple(weights) -> tuple[tuple[str, float], ...]:
    if isinstance(weights, tuple) and all(isinstance(w, tuple) for w in weights):
        weights = dict(weights)
    if not isinstance(weights, Mapping):
        raise ValueError(f"weights must be a mapping objective → weight, got {type(weights).__name__}")
    out = []
    for name, w in weights.items():
        if name not in OBJECTIVE_NAMES:
            raise ValueError(f"unknown objective {name!r} in weights; valid: {', '.join(OBJECTIVE_NAMES)}")
        out.append((name, real(f"weight of {name!r}", w, 0)))
    if not any(w > 0 for _, w in out):
        raise ValueError(f"weights must give at least one objective a weight > 0 (a fitness of nothing ranks "
                         f"nothing), got {dict(out)!r}")
    return tuple(sorted(out))


@dataclass(frozen=True)
class EvaluationSettings:
    """Everything besides morphology and scenario that changes an evaluation (defaults: the paper's): the
    simulation's protocol and driver (``simulation_kwargs``), the objectives' definitions
    (``objective_kwargs``) and the fitness's weights and penalties.

    ``measured_cycles`` and ``cycle_period_s`` default (``None``) to the constants' protocol.
    ``weights``: objective → weight (Eq. 11); default Eq. 12.  ``torque_units``: which torques f_τ spreads over
    (``objectives.TORQUE_READINGS``: ``"joints"``, the 12 swing and lift joint torques, by default;
    ``"leg_joints"``, ``"differential"``, ``"leg"``).  ``dexterity_counts``: what f_d counts as failed
    (``objectives.DEXTERITY_COUNTS``: ``"ik+saturation"`` by default, ``"ik"``).  ``rotation_reference``: f_r
    about the window's ``"mean"`` or the ``"nominal"`` orientation (``objectives.rotational_motion``).
    ``vibration_kind``: ``"peak"`` (Eq. 8) or ``"rms"`` (Eq. 9).  ``driver``: ``"linear"`` (I_sum = Σ|i|) or
    ``"pwm"``.  ``fall_penalty`` and ``min_progress``: see the module docstring.  ``reference_design``: the design
    that normalises (default ``None``, the initial structure; a design study's starting design,
    :mod:`hexapod_gym.study`).
    """

    #: Measured gait cycles per evaluation (None: the constants' protocol, SimulationConstants.measured_cycles).
    measured_cycles: int | None = None
    #: Gait cycle period [s] (None: the constants' SimulationConstants.cycle_period_s).
    cycle_period_s: float | None = None
    #: Battery current model: "linear" (I_sum = Σ|i|, the paper's Eq. 4 reading) or "pwm".
    driver: str = "linear"
    #: Which torques f_τ spreads over (objectives.TORQUE_READINGS): "joints" (the 12 swing and lift joint torques,
    #: paper Eq. 10 and Table 1), "leg_joints" (with the knees), "differential" (the 12 differential motor units,
    #: §5.2) or "leg" (all 18 leg units).
    torque_units: str = DEFAULT_TORQUE_UNITS
    #: What f_d counts as a failed position (objectives.DEXTERITY_COUNTS): "ik+saturation" (out of reach, or a drive
    #: of the leg at its voltage limit: the foot cannot follow its trajectory, paper §4.4) or "ik" (Eq. 5 alone).
    dexterity_counts: str = "ik+saturation"
    #: Vibration objective: "peak" (paper Eq. 8) or "rms" (Eq. 9).
    vibration_kind: str = "peak"
    #: f_r about the measured window's "mean" orientation or the slope-aligned "nominal" one (objectives).
    rotation_reference: str = "mean"
    #: Dexterity penalty (objectives.DEXTERITY_PENALTY; paper Eq. 5: 10).
    dexterity_penalty: float = DEXTERITY_PENALTY
    #: Score of a failed run per scenario, at least this and at most twice it (hexapod_gym.fitness's docstring).
    fall_penalty: float = 10.0
    #: Displacement floor of the energy objective [m] (objectives.MIN_DISPLACEMENT_M).
    min_displacement: float = MIN_DISPLACEMENT_M
    #: Least progress, a fraction of the commanded distance, that counts as walking (objectives.MIN_PROGRESS).
    min_progress: float = MIN_PROGRESS
    #: Objective weights w_o (paper Eq. 11; default Eq. 12: energy, dexterity, rotation, torque, each 1).
    weights: tuple[tuple[str, float], ...] = field(default_factory=lambda: _weights_tuple(EQ12_WEIGHTS))
    #: The robot's constants (hexapod_gym.constants).
    constants: PhysicalConstants = DEFAULT_CONSTANTS
    #: The design whose objectives normalise the fitness (f_o⁰); None: the paper's initial structure.
    reference_design: Morphology | None = None

    def __post_init__(self) -> None:
        object.__setattr__(self, "weights", _weights_tuple(self.weights))
        if self.reference_design is not None and not isinstance(self.reference_design, Morphology):
            raise ValueError(f"reference_design must be a Morphology or None, got "
                             f"{type(self.reference_design).__name__} {self.reference_design!r:.80}")
        if self.driver not in DRIVERS:
            raise ValueError(f"driver {self.driver!r} is unknown; valid: {', '.join(DRIVERS)}")
        check_torque_units(self.torque_units)
        if self.dexterity_counts not in DEXTERITY_COUNTS:
            raise ValueError(f"dexterity_counts {self.dexterity_counts!r} is unknown; valid: "
                             f"{', '.join(map(repr, DEXTERITY_COUNTS))}")
        if self.rotation_reference not in ROTATION_REFERENCES:
            raise ValueError(f"rotation_reference {self.rotation_reference!r} is unknown; valid: "
                             f"{', '.join(map(repr, ROTATION_REFERENCES))}")
        if self.vibration_kind not in ("peak", "rms"):
            raise ValueError(f"vibration_kind {self.vibration_kind!r} is unknown; valid: 'peak', 'rms'")
        for name in ("dexterity_penalty", "fall_penalty", "min_displacement", "min_progress"):
            object.__setattr__(self, name, real(name, getattr(self, name), 0, low_open=True))
        if self.measured_cycles is not None:  # the bound: memory and time grow with it (MAX_MEASURED_CYCLES)
            object.__setattr__(self, "measured_cycles", integer("measured_cycles", self.measured_cycles, 1,
                                                                MAX_MEASURED_CYCLES))
        if self.measured_cycles is not None:
            object.__setattr__(self, "measured_cycles", int(self.measured_cycles))
        if self.cycle_period_s is not None:
            object.__setattr__(self, "cycle_period_s", real(
                "cycle_period_s", self.cycle_period_s, 0, MAX_CYCLE_PERIOD_S, low_open=True,
                unit="s (the bound: see fitness.MAX_CYCLE_PERIOD_S)"))

    @property
    def weight_map(self) -> dict[str, float]:
        return dict(self.weights)

    def with_weights(self, weights: Mapping[str, float]) -> EvaluationSettings:
        return replace(self, weights=_weights_tuple(weights))

    def simulation_kwargs(self) -> dict:
        return dict(constants=self.constants, cycle_period_s=self.cycle_period_s,
                    measured_cycles=self.measured_cycles, driver=self.driver)

    def objective_kwargs(self) -> dict:
        return dict(dexterity_penalty=self.dexterity_penalty, vibration_kind=self.vibration_kind,
                    torque_units=self.torque_units, min_displacement=self.min_displacement,
                    min_progress=self.min_progress, rotation_reference=self.rotation_reference,
                    dexterity_counts=self.dexterity_counts)

    def reference_key(self, scenario: Scenario) -> tuple:
        """Everything that changes the initial structure's objectives in ``scenario``."""
        keep = {f.name: getattr(self, f.name) for f in fields(self) if f.name not in ("weights", "fall_penalty")}
        keep["constants"] = self.constants.fingerprint()
        return (scenario, tuple(sorted(keep.items())))


def _finite(v) -> bool:
    """``math.isfinite`` that says False for an int too large for a float instead of raising OverflowError."""
    try:
        return math.isfinite(v)
    except OverflowError:
        return False


_REFERENCE_CACHE: dict[tuple, Objectives] = {}


def clear_reference_cache() -> None:
    _REFERENCE_CACHE.clear()


def reference_objectives(scenario: Scenario, settings: EvaluationSettings = EvaluationSettings()) -> Objectives:
    """The initial structure's objectives in ``scenario`` with ``settings`` (the normalisation f⁰); the design
    ``settings.reference_design`` instead, where one is given (a design study's own starting design)."""
    key = settings.reference_key(scenario)
    ref = _REFERENCE_CACHE.get(key)
    if ref is None:
        ref = scenario_objectives(settings.reference_design or Morphology(), scenario, settings)
        _REFERENCE_CACHE[key] = ref
    if ref.fell or ref.diverged or ref.no_progress:
        raise ValueError(
            f"the initial structure does not complete scenario ({scenario.label}), so the fitness "
            f"normalisation by it is undefined there; compare raw objectives instead")
    return ref


def weighted_terms(objectives, reference, weights: Iterable[tuple[str, float]]) -> dict[str, float]:
    """The one normalisation of the objectives by the initial structure's: ``w_o·f_o/f⁰_o`` for each
    ``(o, w_o)`` of ``weights`` (dexterity, which has no reference: ``w_d·f_d``).  ``objectives`` and
    ``reference``: ``Objectives`` or mappings of objective names to values (``Objectives.as_dict()``).
    Raises if the reference of a weighted objective is not a positive number."""
    def value(source, name) -> float:
        return float(source[name]) if isinstance(source, Mapping) else getattr(source, name)

    terms = {}
    for name, w in weights:
        if name == "dexterity":
            terms[name] = w * value(objectives, "dexterity")
            continue
        ref_value = value(reference, name)
        if not (math.isfinite(ref_value) and ref_value > 0):
            raise ValueError(f"the initial structure's {name} objective is {ref_value!r}; it cannot normalise")
        terms[name] = w * value(objectives, name) / ref_value
    return terms


def normalised_terms(obj: Objectives, ref: Objectives, settings: EvaluationSettings) -> dict[str, float]:
    """Each weighted term of Eq. 11/12 for a completed run: ``w_o·f_o/f_o⁰`` (dexterity: ``w_d·f_d``)."""
    return weighted_terms(obj, ref, settings.weights)


def scenario_fitness(obj: Objectives, ref: Objectives, settings: EvaluationSettings = EvaluationSettings()) -> float:
    """Fitness of one scenario (Eq. 12 / Eq. 11), with the fall penalty of this module's docstring."""
    if obj.fell or obj.diverged:
        return settings.fall_penalty * (2.0 - obj.completed_fraction)
    if obj.no_progress:
        return settings.fall_penalty * (2.0 - min(max(obj.progress / settings.min_progress, 0.0), 1.0))
    return float(sum(normalised_terms(obj, ref, settings).values()))


# ---------------------------------------------------------------------------------------------- the pipeline
# (morphology, scenario, settings) → trace → objectives → normalised by the initial structure → scenario
# fitness → weighted sum over a scenario set.  ``evaluate``, the envs' final info, the validation and the
# optimiser problems all go through these functions; only where the trace comes from differs (one simulation,
# an env's episode, a batch of simulations).

#: The objectives recorded per scenario in optimiser histories and flat records (``"<scenario>.<key>"``).
RECORDED_OBJECTIVES: tuple[str, ...] = ("energy", "cost_of_transport", "mass", "dexterity", "translation",
                                        "rotation", "vibration", "torque", "displacement", "speed", "saturated",
                                        "liftoff")


@dataclass(frozen=True)
class ScenarioResult:
    """One morphology in one scenario, scored.

    ``reference``: the initial structure's objectives in the same scenario with the same settings (the
    normalisation); ``None`` where there is none (the initial structure does not complete the scenario), and
    then ``fitness`` is NaN.  ``trace``: the simulation's record, if kept.
    """

    objectives: Objectives
    reference: Objectives | None
    fitness: float
    trace: Trace | None = None

    @property
    def flags(self) -> tuple[str, ...]:
        return self.objectives.flags

    def record(self, name: str) -> dict[str, float]:
        """``"<name>.<objective>"`` for :data:`RECORDED_OBJECTIVES`, and ``"<name>.fitness"``."""
        values = self.objectives.as_dict()
        rec = {f"{name}.{key}": float(values[key]) for key in RECORDED_OBJECTIVES}
        rec[f"{name}.fitness"] = self.fitness
        return rec

    def qualified_flags(self, name: str) -> tuple[str, ...]:
        """The flags as ``"<name>:<flag>"`` (their form across a scenario set)."""
        return qualified_flags(name, self.flags)


def trace_objectives(trace: Trace, settings: EvaluationSettings = EvaluationSettings()) -> Objectives:
    """Every objective of ``trace``'s measured window, with the objective options of ``settings``."""
    return objectives_from_trace(trace, **settings.objective_kwargs())


def _simulate(morphology, scenario: Scenario, settings: EvaluationSettings) -> Trace:
    return simulate(morphology, scenario, **settings.simulation_kwargs())


def scenario_objectives(morphology, scenario: Scenario,
                        settings: EvaluationSettings = EvaluationSettings()) -> Objectives:
    """Simulate ``morphology`` in ``scenario`` with ``settings`` and return its raw (not normalised) objectives."""
    return trace_objectives(_simulate(morphology, scenario, settings), settings)


def score_trace(trace: Trace, scenario: Scenario, settings: EvaluationSettings = EvaluationSettings(), *,
                keep_trace: bool = False) -> ScenarioResult:
    """Score a simulation of ``scenario``: its objectives, normalised by the initial structure's, and the scenario
    fitness.  A scenario the initial structure cannot complete has no normalisation: ``ValueError``."""
    ref = reference_objectives(scenario, settings)
    obj = trace_objectives(trace, settings)
    return ScenarioResult(obj, ref, scenario_fitness(obj, ref, settings), trace if keep_trace else None)


def score_scenario(morphology, scenario: Scenario, settings: EvaluationSettings = EvaluationSettings(), *,
                   keep_trace: bool = False) -> ScenarioResult:
    """Simulate ``morphology`` in ``scenario`` with ``settings`` and score it (:func:`score_trace`).  The
    normalisation comes first: a scenario that cannot be normalised raises before anything is simulated."""
    reference_objectives(scenario, settings)
    return score_trace(_simulate(morphology, scenario, settings), scenario, settings, keep_trace=keep_trace)


def weighted_fitness(scenarios, fitness: Mapping[str, float]) -> float:
    """The multi-scenario fitness (Eq. 13), ``Σ_s W_s·f_s`` over weighted scenarios (``.name``, ``.weight``),
    with ``fitness`` each scenario's by name; summed in the set's order."""
    total = 0.0
    for ws in scenarios:
        total += ws.weight * fitness[ws.name]
    return float(total)
