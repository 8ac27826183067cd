"""The hexapod problem: minimise the paper's multi-scenario fitness of a morphology.

One evaluation simulates the built-in gait in each weighted scenario and returns ``Σ_s W_s·f_s``, with ``f_s``
each scenario's fitness as ``hexapod_gym.fitness.score_trace`` scores it and the sum
``hexapod_gym.fitness.weighted_fitness`` (Eq. 13 by default, 12 for the initial structure): the pipeline
``evaluate`` and the envs use.  A batch of points is simulated in :class:`~hexapod_gym.batch.BatchSimulation`
batches (every point × scenario of a chunk stepped together, one MuJoCo call per control period; on ``threads``
threads, each thread a chunk of its own); the one-point ``evaluate`` is the batch of one, so both give the same
fitness bit for bit.  It equals the zero-action episode's ``info["fitness"]`` in the environments.
"""

from __future__ import annotations

import copy
from collections.abc import Mapping, Sequence
from concurrent.futures import ThreadPoolExecutor
from dataclasses import replace

import numpy as np

from optimizers.problem import Evaluation, ParameterSpace, Problem

from .. import __version__
from .._validate import integer
from ..batch import BatchSimulation, contiguous_bounds
from ..constants import DEFAULT_CONSTANTS
from ..constraints import CONSTRAINTS, constraint_column, constraint_values
from ..fidelity import DEFAULT_FIDELITY, FIDELITIES, fidelity_level
from ..fitness import (
    EvaluationSettings,
    reference_objectives,
    score_trace,
    weighted_fitness,
)
from ..morphology import PARAMETER_NAMES, Morphology
from ..scenarios import PAPER_SET, as_weighted_scenarios
from ..simulation import Simulation

__all__ = ["HexapodProblem"]


class HexapodProblem(Problem):
    """Structural optimisation of the Szabad(ka)-III over (a subset of) the paper's 19 parameters.

    ``scenarios``: a weighted scenario set (default the paper's Eq. 13: 2·flat + Uphill30 + Downhill30);
    anything :func:`hexapod_gym.scenarios.as_weighted_scenarios` accepts.  ``parameters``: the optimised
    names (default all 19, in ``PARAMETER_NAMES`` order), searched within the paper's limits (or
    ``bounds={name: (lo, hi)}``); the others are held at ``fixed`` values (default: the initial structure).
    ``settings``: the evaluation settings (objective weights, measured cycles, ...).  ``fidelity``: a named level
    (:data:`hexapod_gym.fidelity.FIDELITIES`, or a :class:`~hexapod_gym.fidelity.Fidelity`): its integrator, step,
    measured cycles and scenarios; ``scenarios`` or ``settings`` that set one of those otherwise are refused.
    ``max_batch``: the most simulations (points × scenarios) stepped together by ``evaluate_batch`` (each holds
    its own model, data and record; a larger batch is run in consecutive chunks).  Each evaluation records the
    physics steps it simulated, ``objectives["physics_steps"]`` (its host-independent cost).
    """

    #: No design scores below 0: each scenario's fitness (paper Eq. 12) is a sum of non-negative ratios
    #: ``f_E/f_E⁰ + f_d + f_r/f_r⁰ + f_τ/f_τ⁰`` (energy, rotation and torque spread are ≥ 0; walking needs
    #: energy), and Eq. 13's weights are non-negative.  The bound cannot be reached.
    fitness_lower_bound = 0.0

    def __init__(self, scenarios=None, settings: EvaluationSettings = EvaluationSettings(), *,
                 parameters: Sequence[str] | None = None, fixed: Mapping[str, float] | None = None,
                 bounds: Mapping[str, tuple[float, float]] | None = None, max_batch: int = 24, fidelity=None):
        self.max_batch = integer("max_batch", max_batch, 1)
        self.fidelity = None if fidelity is None else fidelity_level(fidelity)
        self.scenarios, self.settings = self._at_fidelity(scenarios, settings)
        names = tuple(parameters) if parameters is not None else PARAMETER_NAMES
        unknown = [n for n in names if n not in PARAMETER_NAMES]
        if unknown:
            raise ValueError(f"unknown parameter(s) {', '.join(map(repr, unknown))}; "
                             f"valid: {', '.join(PARAMETER_NAMES)}")
        base = Morphology.from_mapping(dict(fixed or {}))  # validates the fixed values too
        self.fixed = {n: v for n, v in base.to_dict().items() if n not in names}
        bounds = dict(bounds or {})
        bad = [n for n in bounds if n not in names]
        if bad:
            raise ValueError(f"bounds given for parameter(s) not optimised: {', '.join(bad)}")
        for n, bound in bounds.items():
            try:
                b_lo, b_hi = bound
            except (TypeError, ValueError):
                raise ValueError(f"bounds[{n!r}] must be a pair of numbers (low, high), got {bound!r}") from None
            bounds[n] = Morphology.spec(n).check_bounds(b_lo, b_hi)
        lo = np.array([bounds.get(n, (Morphology.spec(n).lower, None))[0] for n in names], dtype=float)
        hi = np.array([bounds.get(n, (None, Morphology.spec(n).upper))[1] for n in names], dtype=float)
        x0 = np.array([base.to_dict()[n] for n in names])
        self.space = ParameterSpace(names, lo, hi, x0)
        #: Each scenario's premises as constraint values (≤ 0 feasible; :mod:`hexapod_gym.constraints`).
        self.constraint_names = self._named_constraints()
        # The normalisation (the initial structure in each scenario) now, not at the first evaluation: a
        # scenario the initial structure cannot complete raises here instead of failing every evaluation.
        for ws in self.scenarios:
            reference_objectives(ws.scenario, self.settings)

    def _named_constraints(self) -> tuple[str, ...]:
        return tuple(constraint_column(ws.name, c) for ws in self.scenarios for c in CONSTRAINTS)

    def _at_fidelity(self, scenarios, settings):
        """The scenario set and settings, at ``self.fidelity`` if one is named (a conflict with it is refused)."""
        sim = DEFAULT_CONSTANTS.simulation  # the settings without what a level sets, for at_fidelity
        self._free_settings = replace(settings, measured_cycles=None, constants=replace(
            settings.constants, simulation=replace(settings.constants.simulation, integrator=sim.integrator,
                                                   timestep=sim.timestep)))
        if self.fidelity is None:
            return as_weighted_scenarios(PAPER_SET if scenarios is None else scenarios), settings
        level = self.fidelity
        if scenarios is not None and as_weighted_scenarios(scenarios) != level.scenarios:
            names = ", ".join(ws.name for ws in level.scenarios)
            raise ValueError(f"fidelity {level.name!r} sets the scenarios ({names}); scenarios={scenarios!r:.80} "
                             f"conflicts with it (give one of them)")
        return level.scenarios, level.settings(settings)

    @property
    def fidelities(self) -> tuple[str, ...]:
        """The named levels from the cheapest up to this problem's own (:data:`~hexapod_gym.fidelity.FIDELITIES`);
        empty where its settings are no named level (a scenario set or a step of its own)."""
        own = self.fidelity.name if self.fidelity is not None else DEFAULT_FIDELITY
        level = FIDELITIES.get(own)
        if level is None or level != self.fidelity and (self.scenarios != level.scenarios or self.settings not in (
                self._free_settings, level.settings(self._free_settings))):
            return ()
        names = list(FIDELITIES)  # finest first
        return tuple(reversed(names[names.index(own):]))

    def at_fidelity(self, name: str) -> HexapodProblem:
        """This problem (parameters, fixed values, bounds, settings) at the named level ``name``, one of
        :attr:`fidelities`."""
        if name not in self.fidelities:
            super().at_fidelity(name)  # the error naming the valid levels
        other = copy.copy(self)
        other.fidelity = FIDELITIES[name]
        other.scenarios, other.settings = other._at_fidelity(None, self._free_settings)
        other.constraint_names = other._named_constraints()
        for ws in other.scenarios:  # the normalisation, now (as the constructor does)
            reference_objectives(ws.scenario, other.settings)
        return other

    @classmethod
    def from_instance(cls, instance_id: str, settings: EvaluationSettings = EvaluationSettings(), **kwargs):
        """The problem of a benchmark instance (:mod:`hexapod_gym.instances`: ``"full19-eq13"``, ``"pair-flat"``,
        …): its parameters optimised, the others at the initial structure, on its scenario set.  ``kwargs``: the
        constructor's other arguments (``max_batch``, …)."""
        from ..instances import instance

        inst = instance(instance_id)
        problem = cls(inst.scenarios, settings, parameters=inst.parameters, **kwargs)
        problem.instance_id = inst.id
        return problem

    def morphology(self, x) -> Morphology:
        """The design at ``x`` (one value per optimised parameter, in ``space.names`` order)."""
        values = np.asarray(x)
        if values.dtype.kind not in "iuf":  # strings, bools, objects: refused, not converted
            raise ValueError(f"x must be a vector of numbers, got dtype {values.dtype} ({x!r:.80})")
        values = values.astype(float)
        if values.shape != (self.space.dim,):
            raise ValueError(f"x must hold {self.space.dim} values, one per optimised parameter "
                             f"({', '.join(self.space.names)}), got shape {values.shape}")
        return Morphology(**{**self.fixed, **dict(zip(self.space.names, values.tolist()))})

    def parameters(self, x) -> dict[str, float]:
        return self.morphology(x).to_dict()

    def warm_up(self) -> None:
        """Evaluate the initial structure once: builds each scenario's model and computes the reference
        objectives (the normalisation) in this process."""
        self.evaluate(self.space.x0)

    def evaluate_batch(self, points, *, threads: int = 1) -> list[Evaluation]:
        """Every point in every scenario as batches of simulations: chunks of at most ``max_batch`` one after
        another, or on ``threads`` threads rounds of ``threads`` equal chunks of at most
        ``max_batch // threads``, each thread building, stepping and scoring one chunk at a time."""
        morphologies = [self.morphology(x) for x in points]
        cases = [(m, ws) for m in morphologies for ws in self.scenarios]
        kwargs = self.settings.simulation_kwargs()

        def chunk_scores(chunk) -> list:  # (ScenarioResult, physics steps) per case; records dropped once scored
            sims = [Simulation(m, ws.scenario, **kwargs) for m, ws in chunk]
            return [(score_trace(trace, ws.scenario, self.settings), trace.physics_steps)
                    for (_, ws), trace in zip(chunk, BatchSimulation(sims, threads=1).run())]

        threads = max(1, min(int(threads), len(cases)))
        if threads == 1:
            scored = [sc for start in range(0, len(cases), self.max_batch)
                      for sc in chunk_scores(cases[start:start + self.max_batch])]
        else:
            # Each of ``threads`` threads builds, steps (one batch, its physics with the GIL released) and
            # scores chunks of max_batch/threads cases in turn: one thread's model builds and scoring overlap the
            # other threads' physics, where shares of one batch would wait for each other at its end; at most
            # max_batch simulations are alive at once, as with one chunk
            for ws in self.scenarios:  # the normalisation runs, once, before the threads need them
                reference_objectives(ws.scenario, self.settings)
            # rounds of one chunk per thread, the chunks as equal as can be: no thread is left with a last
            # chunk while the others idle (60 cases on 2 threads: 6 chunks of 10, not 5 of 12)
            cap = max(1, self.max_batch // threads)
            n_chunks = threads * -(-len(cases) // (threads * cap))
            bounds = contiguous_bounds(len(cases), n_chunks)
            chunks = [cases[a:b] for a, b in zip(bounds[:-1], bounds[1:]) if b > a]
            with ThreadPoolExecutor(threads, thread_name_prefix="hexapod-evaluate") as pool:
                scored = [sc for part in pool.map(chunk_scores, chunks) for sc in part]
        per_point = len(self.scenarios)
        return [self._evaluation(scored[p * per_point:(p + 1) * per_point]) for p in range(len(morphologies))]

    def _evaluation(self, own: Sequence[tuple]) -> Evaluation:
        """One point's evaluation from its ``(ScenarioResult, physics steps)`` per scenario, in the set's order."""
        results = dict(zip((ws.name for ws in self.scenarios), (result for result, _ in own)))
        objectives, flags, constraints = {"physics_steps": float(sum(steps for _, steps in own))}, [], []
        for name, result in results.items():
            objectives.update(result.record(name))
            flags.extend(result.qualified_flags(name))
            constraints.extend(constraint_values(result.objectives, self.settings.min_progress).values())
        fitness = weighted_fitness(self.scenarios, {name: r.fitness for name, r in results.items()})
        return Evaluation(fitness, objectives, tuple(flags), constraints=tuple(constraints))

    def evaluate_stages(self, x):
        """:meth:`evaluate` one measured cycle at a time, for a pruner: after each cycle of every scenario, the
        Eq. 13 fitness of the measured window so far (each scenario's objectives over the cycles run, the same
        functions as the full evaluation's) and the physics steps simulated so far; the last stage's fitness
        and the returned evaluation are :meth:`evaluate`'s, bit for bit.  A scenario that falls ends there, with
        its penalty, in the stage it fell."""
        morphology = self.morphology(x)
        kwargs = self.settings.simulation_kwargs()
        sims = [Simulation(morphology, ws.scenario, **kwargs) for ws in self.scenarios]
        cycles = self.settings.measured_cycles or self.settings.constants.simulation.measured_cycles
        for stage in range(1, cycles + 1):
            for sim in sims:
                plan = sim.plan
                stop = plan.measure_start + stage * (plan.measure_stop - plan.measure_start) // cycles
                while not sim.done and sim.periods_run < stop:
                    sim.advance()
            traces = [sim.trace() for sim in sims]
            own = [(score_trace(trace, ws.scenario, self.settings), trace.physics_steps)
                   for ws, trace in zip(self.scenarios, traces)]
            if stage == cycles:
                evaluation = self._evaluation(own)
                yield stage, evaluation.fitness, evaluation.objectives["physics_steps"]
                return evaluation
            fitness = weighted_fitness(self.scenarios, {ws.name: r.fitness for ws, (r, _) in zip(self.scenarios, own)})
            yield stage, fitness, float(sum(steps for _, steps in own))

    #: The benchmark instance this problem is (``from_instance``), or ``None``.
    instance_id: str | None = None

    def describe(self) -> dict:
        d = super().describe()
        if self.instance_id is not None:
            d["instance"] = self.instance_id
        d.update(
            scenarios=[dict(name=w.name, slope_deg=w.scenario.slope_deg, payload_kg=w.scenario.payload_kg,
                            friction=w.scenario.friction, gait=w.scenario.gait, weight=w.weight)
                       for w in self.scenarios],
            fixed=self.fixed,
            settings={k: v for k, v in vars(self.settings).items() if k not in ("constants", "reference_design")} | {
                "weights": dict(self.settings.weights), "constants": self.settings.constants.fingerprint()} | (
                {} if self.settings.reference_design is None else
                {"reference_design": self.settings.reference_design.to_dict()}),
            version=__version__,
        )
        if self.fidelity is not None:
            d["fidelity"] = self.fidelity.describe()
        return d
