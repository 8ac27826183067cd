"""The hexapod as a multi-objective problem: the objectives of Eq. 12 as a vector instead of their sum.

For each objective ``o`` of ``objectives`` (default Eq. 12's: energy f_E, rotation f_r, torque
differences f_τ) and the weighted scenario set ``s`` (default Eq. 13: 2·flat + Uphill30 + Downhill30)::

    F_o = Σ_s W_s · g_{s,o}

    g_{s,o} = f_{s,o} / f⁰_{s,o}  +  w_d · f_{s,d}     if the run of scenario s completed and walked
    g_{s,o} = P_s                                      if it fell, diverged or made no progress

with ``f⁰_{s,o}`` the initial structure's value in the same scenario with the same settings (the
normalisation of Eq. 12, ``hexapod_gym.fitness.reference_objectives``), ``f_{s,d}`` the dexterity (IK)
penalty of that run and ``w_d`` its weight in the settings (1 in Eq. 12): an IK failure costs the same on
every objective as it does in Eq. 12, so no objective can be bought with unreachable foot targets.
``P_s = fall_penalty·(2 − c) ≥ fall_penalty`` (10 by default) is the scalar scenario fitness of a failed run
(``fitness.scenario_fitness``): a failed scenario puts the fall penalty on every objective, so a design
that falls is dominated by any design that walks with objectives below 10× the initial structure's.
The initial structure scores ``F_o = Σ_s W_s`` on every objective (4 on the paper's set).

The per-scenario ``g_{s,o}`` is ``hexapod_gym.envs.multi_objective.objective_vector`` (the multi-objective
environments' episode sums to ``−g_s``).  Nothing is simulated here: each batch is
:class:`~hexapod_gym.app.problem.HexapodProblem`'s batch (the built-in gait in each scenario, the points'
simulations stepped together), whose per-scenario objectives and flags are read back.  The scalar ``fitness`` is
that problem's Eq. 13 fitness (12 for the initial structure), so the history, plots and the single-objective
plugins see what they see on the scalar problem.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np

from optimizers.problem import Evaluation

from ..envs.multi_objective import EQ12_OBJECTIVES, objective_vector
from ..fitness import EvaluationSettings, reference_objectives
from ..scenarios import PAPER_SET
from .problem import HexapodProblem

__all__ = ["HexapodMOProblem", "EQ12_OBJECTIVES", "MO_OBJECTIVES"]

#: The objectives that can be normalised by the initial structure (Eq. 11's, without dexterity; each is among
#: the objectives ``HexapodProblem`` records per scenario, ``fitness.RECORDED_OBJECTIVES``).
MO_OBJECTIVES = ("energy", "cost_of_transport", "mass", "translation", "rotation", "vibration", "torque")


class HexapodMOProblem(HexapodProblem):
    """Minimise the vector ``(F_o)`` of the module docstring over the paper's parameters.

    Arguments as :class:`~hexapod_gym.app.problem.HexapodProblem`, plus ``objectives``: two or more of
    :data:`MO_OBJECTIVES` (default :data:`EQ12_OBJECTIVES`).  ``objective_names`` are those names; each
    evaluation's ``values`` are the ``F_o`` and its objectives also hold every scenario's
    ``"<scenario>.<o>_normalised"`` term ``g_{s,o}``.
    """

    def __init__(self, scenarios=PAPER_SET, settings: EvaluationSettings = EvaluationSettings(), *,
                 objectives: Sequence[str] = EQ12_OBJECTIVES, **kwargs):
        objectives = tuple(objectives)
        bad = [o for o in objectives if o not in MO_OBJECTIVES]
        if bad or len(objectives) < 2 or len(set(objectives)) != len(objectives):
            raise ValueError(f"objectives must be two or more distinct names of {', '.join(MO_OBJECTIVES)}; "
                             f"got {list(objectives)}")
        super().__init__(scenarios, settings, **kwargs)
        self.objective_names = objectives
        self._dexterity_weight = settings.weight_map.get("dexterity", 0.0)

    def evaluate_batch(self, points, *, threads: int = 1) -> list[Evaluation]:
        """:class:`HexapodProblem`'s batch (all the points' simulations stepped together on ``threads`` threads),
        each evaluation with its objective vector."""
        return [self._with_vector(ev) for ev in super().evaluate_batch(points, threads=threads)]

    def _with_vector(self, ev: Evaluation) -> Evaluation:
        flags = set(ev.flags)
        values = np.zeros(len(self.objective_names))
        objectives = dict(ev.objectives)
        for ws in self.scenarios:
            name = ws.name
            own = {o: ev.objectives[f"{name}.{o}"] for o in (*self.objective_names, "dexterity")}
            own.update({"fell": f"{name}:fall" in flags, "diverged": f"{name}:diverged" in flags,
                        "no_progress": f"{name}:no_progress" in flags})
            ref = reference_objectives(ws.scenario, self.settings).as_dict()
            g = objective_vector(own, ref, ev.objectives[f"{name}.fitness"], self.objective_names,
                                 self._dexterity_weight)
            objectives.update({f"{name}.{o}_normalised": float(v) for o, v in zip(self.objective_names, g)})
            values += ws.weight * g
        return Evaluation(ev.fitness, objectives, ev.flags, tuple(values.tolist()), ev.constraints)
