"""The premises of a walking design as constraint values: each ≤ 0 where the design holds it, > 0 where it fails.

The penalised fitness (:mod:`hexapod_gym.fitness`) folds a failed premise into one number: a fall, a divergence
or a run that does not walk scores the fall penalty, a foot target out of reach or a drive at its limit raises
the dexterity term.  A constrained optimiser wants them apart, as values it can compare (pymoo's ``G``,
Optuna's ``constraints_func``).  Per scenario run, :func:`constraint_values` gives one value per name of
:data:`CONSTRAINTS`; each reads the rule the fitness or the premises already use, with its threshold where it
is defined:

===============  ========================================================================================
``fall``         ``2 − c`` (c: the completed fraction of the measured window) when the run fell or diverged
                 (the fall rules of :mod:`hexapod_gym.failures`), the factor the fall penalty multiplies; 0
                 when it completed
``ik_failure``   the fraction of the window's (sample, leg) foot targets out of reach (``Objectives.ik_failed``,
                 the IK part of f_d; paper Eq. 5: every commanded position reached); feasible at 0, the
                 ``ik_failure`` flag's rule
``saturated``    the fraction of the window with a drive at its voltage limit minus
                 :data:`hexapod_gym.diagnostics.MAX_SATURATED` (the premise a reported optimum holds: the foot
                 follows its trajectory, paper §4.4); a run with no recorded sample counts as saturated
                 throughout
``progress``     ``min_progress − progress`` (:data:`hexapod_gym.objectives.MIN_PROGRESS` unless the
                 settings change it): the ``no_progress`` rule, distance travelled over the distance the gait
                 commands
===============  ========================================================================================

The values are graded (how far from feasible), never clipped; all are finite.  The scalar fitness does not
change: an unconstrained optimiser sees the same penalised number as before.
"""

from __future__ import annotations

import math

from .diagnostics import MAX_SATURATED
from .objectives import Objectives

__all__ = ["CONSTRAINTS", "constraint_values", "constraint_column", "feasible"]

#: The constraint names, in the order their values are listed, and what each measures (module docstring).
CONSTRAINTS: dict[str, str] = {
    "fall": "2 − completed fraction when the run fell or diverged, else 0 (the fall penalty's factor)",
    "ik_failure": "fraction of the foot targets out of reach, feasible at 0 (paper Eq. 5)",
    "saturated": f"fraction of the window with a drive at its voltage limit − {MAX_SATURATED} "
                 f"(diagnostics.MAX_SATURATED, paper §4.4)",
    "progress": "min_progress − progress (objectives.MIN_PROGRESS, the no_progress rule)",
}


def constraint_values(obj: Objectives, min_progress: float) -> dict[str, float]:
    """One run's constraint values by name (:data:`CONSTRAINTS` order); ``min_progress``: the settings' value
    (``EvaluationSettings.min_progress``)."""
    failed = obj.fell or obj.diverged
    saturated = obj.saturated if math.isfinite(obj.saturated) else 1.0
    return {
        "fall": (2.0 - obj.completed_fraction) if failed else 0.0,
        "ik_failure": float(obj.ik_failed),
        "saturated": float(saturated - MAX_SATURATED),
        "progress": float(min_progress - obj.progress),
    }


def constraint_column(scenario_name: str, constraint: str) -> str:
    """The name of a scenario's constraint value across a scenario set (a history column):
    ``"<scenario>.g_<constraint>"``."""
    return f"{scenario_name}.g_{constraint}"


def feasible(values) -> bool:
    """Whether every constraint value is ≤ 0."""
    return all(v <= 0 for v in values)
