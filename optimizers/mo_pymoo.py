"""Multi-objective evolutionary algorithms from pymoo behind ask / tell: NSGA-II, NSGA-III, SMS-EMOA, MOEA/D.

As ``optimizers.ga`` does for the GA, pymoo works in the unit cube (a pymoo problem with ``xl = 0,
xu = 1`` and the run's number of objectives) through its documented ask-and-tell interface
(``algorithm.ask()``, ``Evaluator().eval(StaticProblem(…, F=…), pop)``, ``algorithm.tell(infills=pop)``),
seeded with the plugin's seed.  Generation 0 is pymoo's ``FloatRandomSampling`` with the first individual
replaced by ``space.x0_in_box()`` (``start_at_x0``; for the hexapod, the paper's initial structure).

- ``nsga2``: NSGA-II (Deb et al. 2002): non-dominated sorting and crowding distance; SBX + PM.
- ``nsga3``: NSGA-III (Deb & Jain 2014): reference-direction niching; Das–Dennis directions with the
  most partitions whose count fits in ``popsize`` (``n_partitions`` to choose).
- ``smsemoa``: SMS-EMOA (Beume et al. 2007): survival by the least hypervolume contribution.
- ``moead``: MOEA/D (Zhang & Li 2007), pymoo's ``ParallelMOEAD`` (a whole generation of offspring per
  ask, one per subproblem, so that it evaluates in parallel); its population is the number of
  Das–Dennis directions (the most that fit in ``popsize``), Tchebycheff (2 objectives) or PBI decomposition.

``constraints=True``: the problem's constraint values are told as pymoo's ``G`` (≤ 0 feasible): its survival
ranks the feasible designs by dominance and the infeasible ones after them, by their constraint violation.

Duplicate elimination can shorten a batch; should mating produce none at all, the batch is filled with
uniform random points from the plugin's seeded generator.  Partial last generation: the evaluated prefix
is told (pymoo's survival merges whatever it is given; MOEA/D replaces only the told subproblems).
"""

from __future__ import annotations

import math

import numpy as np
from pymoo.core.population import Population
from pymoo.core.problem import Problem as PymooProblem
from pymoo.core.termination import NoTermination
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM

from .base import Option
from .ga import pymoo_ask, pymoo_tell
from .multiobjective import MultiObjectiveOptimizer

__all__ = ["NSGA2", "NSGA3", "SMSEMOA", "MOEAD", "das_dennis_partitions"]

_COMMON = {
    "popsize": Option(40, "individuals per generation", int, 4),
    "crossover_prob": Option(0.9, "probability that a mating pair is recombined (SBX)", float, 0.0, 1.0),
    "crossover_eta": Option(15.0, "SBX distribution index (larger: children closer to parents)", float, 1.0, 100.0),
    "mutation_eta": Option(20.0, "PM distribution index (larger: smaller mutations)", float, 1.0, 100.0),
    "start_at_x0": Option(True, "put the problem's x0 (projected onto the box) in generation 0", bool),
    "constraints": Option(False, "tell pymoo the problem's constraint values as G (feasibility first)", bool),
}


def das_dennis_partitions(n_objectives: int, popsize: int) -> int:
    """The most partitions ``p`` whose Das–Dennis directions, ``C(p + m − 1, m − 1)``, fit in ``popsize``."""
    p = 1
    while math.comb(p + 1 + n_objectives - 1, n_objectives - 1) <= popsize:
        p += 1
    return p


class _PymooMultiObjective(MultiObjectiveOptimizer):
    """The ask / tell bridge to a pymoo multi-objective algorithm; subclasses build it in ``_algorithm``."""

    libraries = ("pymoo",)
    options = _COMMON
    budget_dependence = ""  # pymoo runs without a termination; the budget only truncates the last generation

    def _operators(self) -> dict:
        c = self.config
        return dict(crossover=SBX(prob=c["crossover_prob"], eta=c["crossover_eta"]), mutation=PM(eta=c["mutation_eta"]))

    def _ref_dirs(self) -> np.ndarray:
        from pymoo.util.ref_dirs import get_reference_directions

        p = self.config.get("n_partitions") or das_dennis_partitions(self.n_objectives, self.config["popsize"])
        return get_reference_directions("das-dennis", self.n_objectives, n_partitions=p)

    def _algorithm(self):
        raise NotImplementedError

    def _setup(self) -> None:
        self.constrained = self.config["constraints"]
        d = self.space.dim
        self.rng = np.random.default_rng(self.seed)
        self.problem = PymooProblem(n_var=d, n_obj=self.n_objectives, xl=np.zeros(d), xu=np.ones(d))
        self.algorithm = self._algorithm()
        self.algorithm.setup(self.problem, termination=NoTermination(), seed=self.seed, verbose=False)
        self._pending: Population | None = None
        self._first = True

    def _ask(self) -> np.ndarray:
        return pymoo_ask(self)

    def _tell_vectors(self, units: np.ndarray, values: np.ndarray) -> None:
        pymoo_tell(self, len(units), values, self.told_constraints if self.constrained else None)


class NSGA2(_PymooMultiObjective):
    """pymoo's NSGA-II (rank and crowding survival, binary tournament, SBX + PM)."""

    name = "nsga2"

    def _algorithm(self):
        from pymoo.algorithms.moo.nsga2 import NSGA2 as PymooNSGA2

        return PymooNSGA2(pop_size=self.config["popsize"], eliminate_duplicates=True, **self._operators())


class NSGA3(_PymooMultiObjective):
    """pymoo's NSGA-III with Das–Dennis reference directions."""

    name = "nsga3"
    options = {**_COMMON, "n_partitions": Option(None, "Das–Dennis partitions (None: the most whose directions "
                                                       "fit in popsize)", int, 1, allow_none=True)}

    def _algorithm(self):
        from pymoo.algorithms.moo.nsga3 import NSGA3 as PymooNSGA3

        dirs = self._ref_dirs()
        if len(dirs) > self.config["popsize"]:
            raise ValueError(f"nsga3: {len(dirs)} reference directions ({self.config['n_partitions']} partitions) "
                             f"do not fit in popsize {self.config['popsize']}; lower n_partitions or raise popsize")
        return PymooNSGA3(dirs, pop_size=self.config["popsize"], eliminate_duplicates=True, **self._operators())


class SMSEMOA(_PymooMultiObjective):
    """pymoo's SMS-EMOA (hypervolume-contribution survival) with a generation of ``popsize`` offspring."""

    name = "smsemoa"

    def _algorithm(self):
        from pymoo.algorithms.moo.sms import SMSEMOA as PymooSMSEMOA

        return PymooSMSEMOA(pop_size=self.config["popsize"], eliminate_duplicates=True, **self._operators())


class MOEAD(_PymooMultiObjective):
    """pymoo's parallel MOEA/D: one offspring per subproblem per generation."""

    name = "moead"
    options = {**_COMMON,
               "n_partitions": Option(None, "Das–Dennis partitions (None: the most whose directions fit in "
                                            "popsize); the population is the number of directions", int, 1,
                                      allow_none=True),
               "n_neighbors": Option(10, "neighbouring subproblems that mate and are replaced", int, 2),
               "prob_neighbor_mating": Option(0.9, "probability of mating within the neighbourhood", float, 0.0, 1.0)}

    def _algorithm(self):
        from pymoo.algorithms.moo.moead import ParallelMOEAD

        dirs = self._ref_dirs()
        c = self.config
        return ParallelMOEAD(dirs, n_neighbors=min(c["n_neighbors"], len(dirs)),
                             prob_neighbor_mating=c["prob_neighbor_mating"], **self._operators())

    def _tell_vectors(self, units: np.ndarray, values: np.ndarray) -> None:
        if getattr(self.algorithm, "indices", None) is not None:  # the subproblems of a told prefix only
            self.algorithm.indices = self.algorithm.indices[: len(units)]
        super()._tell_vectors(units, values)
