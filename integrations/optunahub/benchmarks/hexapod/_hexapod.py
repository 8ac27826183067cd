"""The Szabad(ka)-III hexapod's structural optimisation as an OptunaHub benchmark problem."""

from __future__ import annotations

from typing import Any

import optuna
import optunahub

from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.instances import instances


class Problem(optunahub.benchmarks.BaseProblem):
    """One benchmark instance of hexapod-gym (``Problem.available_instances``), minimised.

    ``instance``: its id, e.g. ``"full19-eq13"`` (the paper's 19 parameters on its three scenarios) or
    ``"pair-flat"`` (two parameters, flat ground).  ``measured_cycles``: gait cycles measured per evaluation
    (``None``: the paper's three; 1 is the cheap setting).  ``constraints``: also give the premises as
    constraint values (fall, IK failure, drive saturation, progress, per scenario; ≤ 0 feasible), set on each
    trial by name.
    """

    available_instances: tuple[str, ...] = tuple(instances())

    def __init__(self, instance: str = "full19-eq13", measured_cycles: int | None = None,
                 constraints: bool = False) -> None:
        if not isinstance(constraints, bool):
            raise ValueError(f"constraints must be True or False, got {constraints!r}")
        self.problem = HexapodProblem.from_instance(instance, EvaluationSettings(measured_cycles=measured_cycles))
        self.constraints = constraints
        space = self.problem.space
        self._search_space = {n: optuna.distributions.FloatDistribution(float(lo), float(hi))
                              for n, lo, hi in zip(space.names, space.lower, space.upper)}
        self._last: tuple[tuple, Any] | None = None  # BaseProblem asks constraints, then the objective

    @property
    def search_space(self) -> dict[str, optuna.distributions.BaseDistribution]:
        return dict(self._search_space)

    @property
    def directions(self) -> list[optuna.study.StudyDirection]:
        return [optuna.study.StudyDirection.MINIMIZE]

    def _evaluation(self, params: dict[str, float]):
        missing = [n for n in self.problem.space.names if n not in params]
        if missing:
            raise ValueError(f"params misses {', '.join(missing)}")
        x = tuple(float(params[n]) for n in self.problem.space.names)
        if self._last is None or self._last[0] != x:
            self._last = (x, self.problem.evaluate(list(x)))
        return self._last[1]

    def evaluate(self, params: dict[str, float]) -> float:
        return self._evaluation(params).fitness

    def evaluate_constraints(self, params: dict[str, float]) -> dict[str, float]:
        if not self.constraints:
            return {}
        return dict(zip(self.problem.constraint_names, self._evaluation(params).constraints))
