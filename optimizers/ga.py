"""A real-coded genetic algorithm: pymoo's ``GA`` with SBX crossover and polynomial mutation, ask / tell.

pymoo works in the unit cube (a ``pymoo`` problem with ``xl = 0, xu = 1``) through its documented
ask-and-tell interface (``algorithm.ask()``, ``Evaluator().eval(StaticProblem(…, F=…), pop)``,
``algorithm.tell(infills=pop)``).  Generation 0 is pymoo's ``FloatRandomSampling`` with the first
individual replaced by ``space.x0_in_box()`` (``start_at_x0``); later generations are ``popsize``
offspring of binary-tournament parents, and survival keeps the best ``popsize`` of parents + offspring.

``cga`` (:class:`ConstrainedGA`) is the same GA told the problem's constraint values as pymoo's ``G``
(``n_ieq_constr`` of them, ≤ 0 feasible): pymoo's survival and tournament then rank by constraint violation first
and by fitness among the feasible (Deb's feasibility rules), so a penalty-free feasible design beats any
infeasible one, whatever their fitnesses.

Duplicate elimination can leave a generation with fewer than ``popsize`` offspring (a shorter batch);
should mating produce none at all, the batch is filled with uniform random points from the plugin's seeded
generator.  Partial last generation: the evaluated prefix is told (pymoo merges whatever it is given).
"""

from __future__ import annotations

import numpy as np
from pymoo.algorithms.soo.nonconvex.ga import GA as PymooGA
from pymoo.core.evaluator import Evaluator
from pymoo.core.population import Population
from pymoo.core.problem import Problem as PymooProblem
from pymoo.core.termination import NoTermination
from pymoo.operators.crossover.sbx import SBX
from pymoo.operators.mutation.pm import PM
from pymoo.problems.static import StaticProblem

from .base import Optimizer, Option

__all__ = ["GA", "ConstrainedGA", "pymoo_ask", "pymoo_tell"]


class GA(Optimizer):
    """pymoo's real-coded GA (SBX + PM) behind ask / tell; options in :attr:`options`."""

    name = "ga"
    budget_dependence = ""  # the budget only truncates the last generation
    libraries = ("pymoo",)
    options = {
        "popsize": Option(50, "individuals per generation", int, 2),
        "crossover_prob": Option(0.9, "probability that a mating pair is recombined (SBX)", float, 0.0, 1.0),
        "crossover_eta": Option(15.0, "SBX distribution index (larger: children closer to parents)", float, 1.0, 100.0),
        "mutation_prob": Option(0.9, "probability that an offspring is mutated (PM)", float, 0.0, 1.0),
        "mutation_eta": Option(20.0, "PM distribution index (larger: smaller mutations)", float, 1.0, 100.0),
        "start_at_x0": Option(True, "put the problem's x0 (projected onto the box) in generation 0", bool),
    }

    def _setup(self) -> None:
        c, d = self.config, self.space.dim
        self.rng = np.random.default_rng(self.seed)
        self.problem = PymooProblem(n_var=d, n_obj=1, xl=np.zeros(d), xu=np.ones(d))
        self.algorithm = PymooGA(pop_size=c["popsize"], eliminate_duplicates=True,
                                 crossover=SBX(prob=c["crossover_prob"], eta=c["crossover_eta"]),
                                 mutation=PM(prob=c["mutation_prob"], eta=c["mutation_eta"]))
        self.algorithm.setup(self.problem, termination=NoTermination(), seed=self.seed, verbose=False)
        self._pending: Population | None = None
        self._first = True

    def _ask(self) -> np.ndarray:
        return pymoo_ask(self)

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        pymoo_tell(self, len(units), fitnesses[:, None], self.told_constraints if self.constrained else None)


class ConstrainedGA(GA):
    """:class:`GA` with the problem's constraints as pymoo's ``G`` (module docstring)."""

    name = "cga"
    constrained = True


def pymoo_ask(opt) -> np.ndarray:
    """The next batch of a plugin that drives a pymoo algorithm (``opt.algorithm``, ``opt.rng``, ``opt.config``
    with ``popsize`` and ``start_at_x0``): pymoo's ``ask()``, a uniform random batch from the plugin's generator if
    mating produced none, and ``space.x0_in_box()`` as the first point of the first batch."""
    pop = opt.algorithm.ask()
    if pop is None or len(pop) == 0:
        opt.algorithm.termination.force_termination = False
        pop = Population.new("X", opt.rng.random((opt.config["popsize"], opt.space.dim)))
    if opt._first and opt.config["start_at_x0"]:
        pop[0].set("X", opt.space.to_unit(opt.space.x0_in_box()))
    opt._first = False
    opt._pending = pop
    return np.array(pop.get("X"), dtype=float)


def pymoo_tell(opt, n: int, F: np.ndarray, G: np.ndarray | None = None) -> None:
    """Tell the pymoo algorithm the objective values ``F`` (n × objectives) of the first ``n`` asked points, and
    their constraint values ``G`` (n × constraints, ≤ 0 feasible), if any: the pymoo problem's ``n_ieq_constr``
    is their number (known at the first tell)."""
    pop = opt._pending[:n]
    if G is None:
        Evaluator().eval(StaticProblem(opt.problem, F=F), pop)
    else:
        opt.problem.n_ieq_constr = G.shape[1]
        Evaluator().eval(StaticProblem(opt.problem, F=F, G=G), pop)
    opt.algorithm.tell(infills=pop)
    opt._pending = None
