"""Benchmark instances: which parameters are optimised and on which scenario set, each under a stable id.

As IOHprofiler numbers its problems and instances and OptunaHub names its benchmarks, an instance id names one
fixed problem: ``"<subspace>-<scenario set>"``, e.g. ``"full19-eq13"`` (the paper's main problem) or
``"pair-flat"``.  The parameters not optimised are held at the paper's initial structure (Table 2), the search
box is the paper's (Table 2's limits).  The evaluation settings (measured cycles, …) are not part of the id; they
are given with it (``HexapodProblem.from_instance(id, settings)``).

Subspaces (:data:`SUBSPACES`):

* ``full19`` — all 19 parameters;
* ``step1`` — the 10 the paper optimised in its first step (Table 7's ``two_step_first`` columns: the highest
  convergence rates of its 19-parameter runs);
* ``step2`` — the 11 of its second step (Table 7's ``two_step_second`` columns: the 9 the first step left and
  the two it carried over, body height and inner Y offset);
* ``pair`` — two parameters, for plots of the fitness landscape and for teaching: ``trajectory_height`` and
  ``outer_trajectory_x_offset`` (see :data:`PAIR` for why these two).

Scenario sets (:data:`SCENARIO_SETS`): ``eq13`` (the paper's 2·flat + uphill30 + downhill30), ``flat``,
``slopes15``, ``slopes30``, ``slopes40`` (up and down that slope, weight 1 each) and ``payloads`` (flat ground with
each of the catalogue's payloads, 0.5 … 2.5 kg, weight 1 each).
"""

from __future__ import annotations

from dataclasses import dataclass

from .morphology import PARAMETER_NAMES, paper_optimised
from .scenarios import CATALOGUE, PAPER_SET, WeightedScenario

__all__ = ["Instance", "SUBSPACES", "SCENARIO_SETS", "PAIR", "instances", "instance"]

#: The two parameters of the ``pair`` subspace.  Chosen by a one-at-a-time screen of all 19 (each at its lower
#: and its upper limit, the others at the initial structure; Eq. 13, one measured cycle;
#: ``benchmarks/instance_screen.py``, its output in ``benchmarks/reference/instances/pair_screen.txt``): these two
#: change the fitness most over their ranges (15.7 and 4.5 against at most 1.8 for any other), they act on
#: different things (the foot's lift, the outer feet's fore-aft placement), and the upper end of the step height
#: breaks a premise, so the plane shows a constraint boundary too.
PAIR: tuple[str, str] = ("trajectory_height", "outer_trajectory_x_offset")

#: Subspace name → the optimised parameters (``PARAMETER_NAMES`` order).
SUBSPACES: dict[str, tuple[str, ...]] = {
    "full19": PARAMETER_NAMES,
    "step1": paper_optimised("two_step_first_120x40"),
    "step2": paper_optimised("two_step_second_120x40"),
    "pair": tuple(n for n in PARAMETER_NAMES if n in PAIR),
}

_BY_NAME = {s.name: s for s in CATALOGUE}


def _both_ways(deg: int) -> tuple[WeightedScenario, ...]:
    return tuple(WeightedScenario(n, _BY_NAME[n].scenario, 1.0) for n in (f"uphill{deg}", f"downhill{deg}"))


#: Scenario set name → its weighted scenarios.
SCENARIO_SETS: dict[str, tuple[WeightedScenario, ...]] = {
    "eq13": PAPER_SET,
    "flat": (WeightedScenario("flat", _BY_NAME["flat"].scenario, 1.0),),
    "slopes15": _both_ways(15),
    "slopes30": _both_ways(30),
    "slopes40": _both_ways(40),
    "payloads": tuple(WeightedScenario(s.name, s.scenario, 1.0) for s in CATALOGUE if s.name.startswith("payload")),
}


@dataclass(frozen=True)
class Instance:
    """One benchmark instance: its id, the optimised parameters and the weighted scenario set."""

    id: str
    subspace: str
    scenario_set: str
    parameters: tuple[str, ...]
    scenarios: tuple[WeightedScenario, ...]

    @property
    def dimension(self) -> int:
        return len(self.parameters)


def instances() -> dict[str, Instance]:
    """Every instance by id: each subspace on each scenario set."""
    return {f"{sub}-{sset}": Instance(f"{sub}-{sset}", sub, sset, names, SCENARIO_SETS[sset])
            for sub, names in SUBSPACES.items() for sset in SCENARIO_SETS}


def instance(instance_id: str) -> Instance:
    """The instance of ``instance_id``; an unknown id is a one-line ``ValueError`` listing the valid ones."""
    known = instances()
    if not isinstance(instance_id, str) or instance_id not in known:
        raise ValueError(f"unknown instance {instance_id!r}; valid: {', '.join(known)}")
    return known[instance_id]
