"""Our :class:`~optimizers.problem.Problem` as an Optuna objective and an OptunaHub-style benchmark problem.

:class:`OptunaProblem` has the interface of ``optunahub.benchmarks.BaseProblem`` (modelled on OptunaHub's
human-powered-aircraft benchmark ``hpa``): ``search_space`` (a ``FloatDistribution`` per parameter, over
the box in SI units), ``directions``, ``evaluate(params: dict)`` and ``__call__(trial)``, so
``study.optimize(problem, n_trials=…)`` runs it, and so does any tool written for OptunaHub benchmarks.
optunahub itself is not needed; when it is installed the class is registered as a virtual subclass of
its ``BaseProblem``.  ``__call__`` stores the evaluation's objectives and flags as the trial's user
attributes; with ``constraints=True`` (a problem with ``constraint_names``) also the constraint values, as the
trial's constraints by name (``Trial.set_constraint``, ≤ 0 feasible), which Optuna's constrained samplers (TPE,
NSGA-II, GP) read; ``evaluate_constraints`` gives them for a point.

``pruning=True`` evaluates each trial in the problem's stages (:meth:`~optimizers.problem.Problem.evaluate_stages`;
the hexapod problem's: one measured gait cycle of every scenario each), reports the running fitness after each
(``trial.report(value, stage)``) and stops the trial when the study's pruner says so (``optuna.TrialPruned``; the
stage and the cost spent, in the problem's unit, as the trial's user attributes ``pruned_at`` and ``cost``).  A
trial that runs to its end gets :meth:`evaluate`'s value, bit for bit.  Pruning needs one objective (Optuna reports
one value per step).

``objectives``: ``None`` (one objective: the fitness, minimised); or a sequence of keys of
``Evaluation.objectives`` (e.g. ``("flat.energy", "flat.rotation")`` of ``HexapodProblem``) for a
multi-objective study, one direction per key, all minimised — ``directions`` then has one entry per
objective and ``evaluate`` returns a list.

To run Optuna's samplers with our executors, batches and resumable store, use the registry's
``optuna:<SamplerName>`` plugins instead (``minimize(problem, budget, optimizer="optuna:TPESampler")``).

Snippet (TPE for 30 trials on the cheap stand-in problem)::

    import optuna
    from optimizers import QuadraticProblem
    from optimizers.integrations.optuna import OptunaProblem

    problem = OptunaProblem(QuadraticProblem(4))
    study = optuna.create_study(directions=problem.directions, sampler=optuna.samplers.TPESampler(seed=0))
    study.optimize(problem, n_trials=30)
    print(study.best_value, study.best_params)
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

from ..problem import Evaluation, Problem
from ._deps import require
from ._points import check_constraints, check_params

__all__ = ["OptunaProblem"]


def _optuna():
    return require("optuna", "optuna", "the Optuna adapter")


class OptunaProblem:
    """``problem`` as an OptunaHub-style benchmark problem (see the module docstring)."""

    def __init__(self, problem: Problem, *, objectives: Sequence[str] | None = None, constraints: bool = False,
                 pruning: bool = False):
        optuna = _optuna()
        self.problem = problem
        self.constraints = check_constraints(problem, constraints)
        self.objectives = None if objectives is None else tuple(objectives)
        if self.objectives is not None and not self.objectives:
            raise ValueError("objectives must name at least one key of Evaluation.objectives, or be None")
        if not isinstance(pruning, bool):
            raise ValueError(f"pruning must be True or False, got {pruning!r}")
        if pruning and self.objectives is not None and len(self.objectives) > 1:
            raise ValueError("pruning=True needs one objective (Optuna's pruners compare one reported value per "
                             f"stage), got objectives={list(self.objectives)}")
        self.pruning = pruning
        space = problem.space
        self._search_space = {n: optuna.distributions.FloatDistribution(float(lo), float(hi))
                              for n, lo, hi in zip(space.names, space.lower, space.upper)}

    @property
    def search_space(self) -> dict:
        """Parameter name → ``optuna.distributions.FloatDistribution`` over the search box (SI units)."""
        return dict(self._search_space)

    @property
    def directions(self) -> list:
        """``[StudyDirection.MINIMIZE]`` once per objective."""
        optuna = _optuna()
        return [optuna.study.StudyDirection.MINIMIZE] * (1 if self.objectives is None else len(self.objectives))

    def evaluation(self, params: Mapping[str, float]) -> Evaluation:
        """Our :class:`Evaluation` of the point ``params`` (every parameter by name, each a finite real number
        inside the box: checked before anything is evaluated)."""
        return self.problem.evaluate(check_params(self.problem.space, params))

    def values(self, ev: Evaluation) -> float | list[float]:
        """What Optuna is told for ``ev``: the fitness, or the listed objectives."""
        if self.objectives is None:
            return ev.fitness
        missing = [k for k in self.objectives if k not in ev.objectives]
        if missing:
            raise ValueError(f"objective(s) {', '.join(map(repr, missing))} not in the evaluation; "
                             f"available: {', '.join(ev.objectives)}")
        return [float(ev.objectives[k]) for k in self.objectives]

    def evaluate(self, params: Mapping[str, float]) -> float | list[float]:
        """The objective value(s) at ``params`` (``optunahub.benchmarks.BaseProblem.evaluate``)."""
        return self.values(self.evaluation(params))

    def evaluate_constraints(self, params: Mapping[str, float]) -> dict[str, float]:
        """The constraint values at ``params`` by name (``problem.constraint_names``; empty without
        ``constraints=True``), each ≤ 0 where the point is feasible: ``optunahub.benchmarks.BaseProblem``'s
        ``evaluate_constraints``."""
        if not self.constraints:
            return {}
        return dict(zip(self.problem.constraint_names, self.evaluation(params).constraints))

    def __call__(self, trial) -> float | list[float]:
        params = {name: trial.suggest_float(name, d.low, d.high) for name, d in self._search_space.items()}
        ev = self._staged(trial, params) if self.pruning else self.evaluation(params)
        for key, value in ev.objectives.items():
            trial.set_user_attr(key, value)
        trial.set_user_attr("flags", list(ev.flags))
        if self.constraints:
            for key, value in zip(self.problem.constraint_names, ev.constraints):
                trial.set_constraint(key, value)
        return self.values(ev)

    def _staged(self, trial, params: Mapping[str, float]) -> Evaluation:
        """The trial's evaluation stage by stage, reporting each stage's running value; pruned when the pruner says."""
        stages = self.problem.evaluate_stages(check_params(self.problem.space, params))
        while True:
            try:
                stage, fitness, cost = next(stages)
            except StopIteration as end:
                return end.value
            trial.set_user_attr("cost", float(cost))
            trial.report(float(fitness), stage)
            if trial.should_prune():
                stages.close()
                trial.set_user_attr("pruned_at", int(stage))
                raise _optuna().TrialPruned(f"pruned after stage {stage}: running fitness {fitness!r}")


def _register_with_optunahub() -> None:
    try:
        import optunahub.benchmarks
    except ImportError:
        return
    optunahub.benchmarks.BaseProblem.register(OptunaProblem)


_register_with_optunahub()
