"""What a run of the main job is asked to do: :class:`RunConfig` and the defaults (imported by the command line's
parser, so this module stays light: no optimiser plugin is imported here)."""

from __future__ import annotations

import argparse
import numbers
from dataclasses import dataclass
from pathlib import Path

from optimizers.base import MAX_SEED

from ..fidelity import fidelity_level
from ..fitness import MAX_MEASURED_CYCLES

__all__ = ["RunConfig", "ParetoConfig", "DEFAULT_BUDGET", "DEFAULT_POPULATION", "DEFAULT_EXECUTOR", "PAPER_POPULATION",
           "PAPER_GENERATIONS", "MAX_POPULATION"]

#: Default budget of ``optimize``: 30 generations of the default population (``benchmarks/reference/main-job/``
#: holds a run of it, with its wall time).
DEFAULT_BUDGET = 1200
#: Default executor of ``optimize`` and ``pareto``: this process, each generation one ``evaluate_batch`` stepped
#: on ``workers`` threads (the same history as ``"processes"``, bit for bit; its time and memory against the
#: processes': ``benchmarks/reference/main_job_memory/``).
DEFAULT_EXECUTOR = "batched"
#: Default population of the inner PSO (and of population-based plugins).
DEFAULT_POPULATION = 40
#: The paper's PSO settings for ``--paper`` (§5.4: 80 × 30 per step).
PAPER_POPULATION, PAPER_GENERATIONS = 80, 30
#: The largest population a run takes: 1000 × the paper's largest swarm (120, Table 7), whose arrays
#: (population × 19 parameters × 8 bytes) stay near 20 MB; 10⁸ would ask NumPy for 15 GB per array.
MAX_POPULATION = 120_000


def _words(name: str, value, what: str, example: str) -> tuple[str, ...]:
    """A sequence of strings as a tuple, or a one-line error naming the field (a lone string is refused: it is not
    a sequence of words here)."""
    if isinstance(value, str) or not isinstance(value, (tuple, list)) or not all(isinstance(v, str) for v in value):
        raise ValueError(f"{name} must be a sequence of {what} (e.g. {example}), got {value!r}")
    return tuple(value)


@dataclass(frozen=True)
class RunConfig:
    """What one run of the main job (``hexapod-gym optimize``) is asked to do; ``None``: the default.

    Build it in code and pass it to :func:`hexapod_gym.app.runs.run_optimization`, or let the command line
    parse into it (:meth:`from_args`); both check the same way.  ``resume``: continue the run in that
    directory exactly as its config.json says (then only ``executor`` and ``workers`` may be given, and a larger
    ``budget``, which extends a finished run where its optimiser allows it; nothing else may).  ``out``: the run
    directory of a new run (default ``runs/<time>-<optimizer>-seed<seed>``).

    ======================  ==============================================================================
    ``optimizer``           a registered optimiser (default ``"two-step"``)
    ``inner``               two-step's inner optimiser (default ``"pso"``)
    ``budget``              evaluations (default :data:`DEFAULT_BUDGET`; ``paper``: 80 × 30 per step)
    ``population``          population / swarm size (default :data:`DEFAULT_POPULATION`; ``paper``: 80)
    ``workers``             parallel evaluations (default 2; 1 on the ``serial`` executor)
    ``executor``            ``batched`` (default: :data:`DEFAULT_EXECUTOR`), ``serial``, ``processes``, ``dask-local``,
                            ``dask://HOST:PORT``
    ``seed``                random seed, 0 … 2³² − 1 (default 0)
    ``scenarios``           scenario words (names, ids, ``slope_deg=…,payload_kg=…[,weight=…]``); default
                            ``()``: the paper's Eq. 13 set
    ``measured_cycles``     measured gait cycles per evaluation, 1 … ``MAX_MEASURED_CYCLES`` (default 3)
    ``fidelity``            a named fidelity level (:data:`hexapod_gym.fidelity.FIDELITIES`; default: the
                            problem's own settings, the ``"converged"`` level); ``scenarios`` and
                            ``measured_cycles`` may not set otherwise what it sets, nor may a ``study`` be given
    ``paper``               the paper's PSO settings (80 particles × 30 generations per step)
    ``quiet``               no progress bar or progress lines
    ``figures``             write the figures and renders
    ``instance``            a benchmark instance id (:mod:`hexapod_gym.instances`, e.g. ``"step1-eq13"``): its
                            parameters and scenario set (then ``scenarios`` and ``study`` cannot be given)
    ``study``               a design study file (:mod:`hexapod_gym.study`): the robot's constants, search space,
                            scenarios and evaluation settings (then ``scenarios`` cannot be given;
                            ``measured_cycles`` overrides the study's)
    ======================  ==============================================================================
    """

    optimizer: str | None = None
    inner: str | None = None
    budget: int | None = None
    population: int | None = None
    workers: int | None = None
    executor: str | None = None
    seed: int | None = None
    scenarios: tuple[str, ...] = ()
    measured_cycles: int | None = None
    paper: bool = False
    fidelity: str | None = None
    out: str | Path | None = None
    resume: str | Path | None = None
    quiet: bool = False
    figures: bool = True
    study: str | Path | None = None
    instance: str | None = None

    def __post_init__(self) -> None:
        for name in ("optimizer", "inner", "executor", "instance"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, str) and value):
                raise ValueError(f"RunConfig.{name} must be a non-empty string or None, got {value!r}")
        for name, lo, hi in (("budget", 1, None), ("population", 2, MAX_POPULATION), ("workers", 1, None),
                             ("seed", 0, MAX_SEED), ("measured_cycles", 1, MAX_MEASURED_CYCLES)):
            value = getattr(self, name)
            if value is None:
                continue
            if isinstance(value, bool) or not isinstance(value, numbers.Integral) or value < lo or (
                    hi is not None and value > hi):
                raise ValueError(f"RunConfig.{name} must be an integer in [{lo}, {'inf' if hi is None else hi}] "
                                 f"or None, got {value!r}")
            object.__setattr__(self, name, int(value))
        if self.fidelity is not None:
            fidelity_level(self.fidelity if isinstance(self.fidelity, str) else repr(self.fidelity))
        object.__setattr__(self, "scenarios", _words("RunConfig.scenarios", self.scenarios, "scenario words",
                                                     "('flat', 'uphill30')"))
        for name in ("paper", "quiet", "figures"):
            if not isinstance(getattr(self, name), bool):
                raise ValueError(f"RunConfig.{name} must be True or False, got {getattr(self, name)!r}")
        for name in ("out", "resume", "study"):
            value = getattr(self, name)
            if value is not None and not (isinstance(value, (str, Path)) and str(value)):
                raise ValueError(f"RunConfig.{name} must be a path or None, got {value!r}")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> RunConfig:
        """The run ``hexapod-gym optimize`` was asked for (its parsed arguments)."""
        return cls(optimizer=args.optimizer, inner=args.inner, budget=args.budget, population=args.population,
                   workers=args.workers, executor=args.executor, seed=args.seed,
                   scenarios=tuple(args.scenario or ()), measured_cycles=args.cycles, paper=bool(args.paper),
                   fidelity=getattr(args, "fidelity", None),
                   out=args.out, resume=args.resume, quiet=bool(args.quiet), figures=not args.no_figures,
                   study=getattr(args, "study", None), instance=getattr(args, "instance", None))


@dataclass(frozen=True)
class ParetoConfig(RunConfig):
    """What one multi-objective run (``hexapod-gym pareto``) is asked to do: a :class:`RunConfig` (its ``optimizer``
    default is ``"nsga2"``, its ``budget`` default 1200) and

    ======================  ==============================================================================
    ``objectives``          the objectives' names (two or more, distinct); default ``()``: Eq. 12's energy,
                            rotation and torque
    ``optimum``             a design file (e.g. an ``optimize`` run's summary.json) to mark on the front
    ``constraints``         tell the optimiser the premises as constraints and take the front of the feasible
                            designs
    ======================  ==============================================================================

    Pass it to :func:`hexapod_gym.app.pareto_run.run_pareto`.
    """

    objectives: tuple[str, ...] = ()
    optimum: str | Path | None = None
    constraints: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        if not isinstance(self.constraints, bool):
            raise ValueError(f"ParetoConfig.constraints must be True or False, got {self.constraints!r}")
        object.__setattr__(self, "objectives", _words("ParetoConfig.objectives", self.objectives, "objective names",
                                                      "('energy', 'rotation')"))
        if self.optimum is not None and not (isinstance(self.optimum, (str, Path)) and str(self.optimum)):
            raise ValueError(f"ParetoConfig.optimum must be a path or None, got {self.optimum!r}")

    @classmethod
    def from_args(cls, args: argparse.Namespace) -> ParetoConfig:
        """The run ``hexapod-gym pareto`` was asked for (its parsed arguments)."""
        return cls(optimizer=args.optimizer, budget=args.budget, population=args.population, workers=args.workers,
                   executor=args.executor, seed=args.seed, scenarios=tuple(args.scenario or ()),
                   measured_cycles=args.cycles, out=args.out, resume=args.resume, quiet=bool(args.quiet),
                   figures=not args.no_figures, study=getattr(args, "study", None),
                   objectives=tuple(args.objective or ()), optimum=args.optimum,
                   instance=getattr(args, "instance", None), constraints=bool(getattr(args, "constraints", False)))
