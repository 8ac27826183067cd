"""Successive halving across a problem's fidelity levels, as an optimiser plugin (``"mf-halving"``).

Each generation, CMA-ES (:mod:`optimizers.cmaes`) proposes ``popsize`` candidates.  They are evaluated at the
problem's cheapest level (``Problem.fidelities``, through ``Problem.at_fidelity``); the best ``1/eta`` of them go on
to the next level, and so on; the candidates that reach the last level but one are what the plugin asks, and
``minimize`` evaluates them at the problem's own level (the history holds those, as any run's).  CMA-ES is then told
every candidate's rank: those that went further before those eliminated earlier, each group in the order of the
last level it was evaluated at (CMA-ES uses only the ranks).

The budget counts the evaluations at the problem's own level; the screening evaluations come on top of it.
:meth:`report` counts them per level, with their physics steps where the problem records them
(``objectives["physics_steps"]``), so the run's whole cost is the history's plus the report's.  ``levels``: the
levels used, cheapest first, names separated by commas (default: every level of the problem).

The screening runs in the process that drives the run, one ``evaluate_batch`` per level and generation, on ``threads``
threads; its evaluations are deterministic, so a resumed run asks what the uninterrupted one would have.
"""

from __future__ import annotations

import math

import numpy as np

from .base import Optimizer, Option
from .cmaes import CMAES

__all__ = ["SuccessiveHalving"]


class SuccessiveHalving(Optimizer):
    """Screen CMA-ES's candidates level by level, promoting the best ``1/eta`` (see the module docstring)."""

    name = "mf-halving"
    budget_dependence = ""  # the budget only truncates the last generation
    libraries = ("cma",)
    options = {
        "popsize": Option(27, "candidates per generation, screened at the cheapest level", int, 2),
        "eta": Option(3, "each level keeps the best 1/eta of the candidates it evaluates", int, 2),
        "levels": Option("", "fidelity levels used, cheapest first, separated by commas (empty: all the "
                             "problem's)", str),
        "sigma0": Option(0.3, "CMA-ES's initial step size, in box widths", float, 1e-6, 1.0),
        "threads": Option(1, "threads each screening evaluate_batch call may use (the cores of the process that "
                             "drives the run; the evaluations do not depend on them)", int, 1),
    }
    _CONFIG = (*Optimizer._CONFIG, "_problem", "_screens")

    def _setup(self) -> None:
        self.inner = CMAES(self.space, self.seed, popsize=self.config["popsize"], sigma0=self.config["sigma0"])
        self._problem = None
        self._screens: list = []
        self._levels: tuple[str, ...] = ()
        self._candidates: list[np.ndarray] = []
        self._reached: np.ndarray = np.zeros(0, int)  # per candidate: the last level it was evaluated at
        self._last: np.ndarray = np.zeros(0)  # per candidate: its fitness there
        self._promoted: np.ndarray = np.zeros(0, int)
        #: per screening level: evaluations and physics steps
        self.screened: dict[str, dict[str, int]] = {}

    def bind_problem(self, problem) -> None:
        """The problem whose cheaper levels screen the candidates (``minimize`` binds the one it optimises)."""
        levels = tuple(problem.fidelities)
        if self.config["levels"]:
            asked = tuple(n.strip() for n in self.config["levels"].split(",") if n.strip())
            unknown = [n for n in asked if n not in levels]
            if unknown or len(set(asked)) != len(asked) or asked != tuple(n for n in levels if n in asked):
                raise ValueError(f"{self.name}: option 'levels' must name distinct levels of the problem, cheapest "
                                 f"first; got {self.config['levels']!r}, the problem's: {', '.join(levels) or 'none'}")
            if asked[-1] != levels[-1]:
                asked = (*asked, levels[-1])  # the problem's own level is always the last
            levels = asked
        if len(levels) < 2:
            raise ValueError(f"{self.name}: the problem has no cheaper fidelity level to screen at (Problem.fidelities "
                             f"= {tuple(problem.fidelities)!r}); give it one, e.g. HexapodProblem() or "
                             f"HexapodProblem(fidelity='medium')")
        survivors = self.config["popsize"]
        for _ in levels[:-1]:
            survivors = math.ceil(survivors / self.config["eta"])
        self._problem, self._levels = problem, levels
        self._screens = [problem.at_fidelity(name) for name in levels[:-1]]
        self.screened = {name: {"evaluations": 0, "physics_steps": 0} for name in levels[:-1]}

    def _ask(self) -> np.ndarray:
        if self._problem is None:
            raise RuntimeError(f"{self.name}: no problem bound (minimize binds it; call bind_problem(problem))")
        self._candidates = self.inner.ask()
        units = self.space.to_unit(np.array(self._candidates))
        xs = [np.clip(self.space.from_unit(u), self.space.lower, self.space.upper) for u in units]  # as ask() gives
        n = len(xs)
        self._reached, self._last = np.zeros(n, int), np.full(n, np.inf)
        alive = np.arange(n)
        for k, (name, screen) in enumerate(zip(self._levels[:-1], self._screens)):
            evaluations = screen.evaluate_batch([xs[i] for i in alive], threads=self.config["threads"])
            counts = self.screened[name]
            counts["evaluations"] += len(evaluations)
            counts["physics_steps"] += int(sum(ev.objectives.get("physics_steps", 0) for ev in evaluations))
            self._reached[alive] = k
            self._last[alive] = [ev.fitness for ev in evaluations]
            keep = math.ceil(len(alive) / self.config["eta"])
            alive = alive[np.argsort(self._last[alive], kind="stable")[:keep]]
        self._promoted = alive
        return units[alive]

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        if len(units) < len(self._promoted):  # a truncated last generation: CMA-ES is told nothing
            return
        top = len(self._levels) - 1
        self._reached[self._promoted] = top
        self._last[self._promoted] = fitnesses
        order = np.lexsort((self._last, -self._reached))  # further first, then by the last level's fitness
        ranks = np.empty(len(order))
        ranks[order] = np.arange(len(order), dtype=float)
        self.inner.tell(self._candidates, ranks)

    def report(self) -> dict:
        return {"screening": {"levels": dict(self.screened),
                              "physics_steps": int(sum(c["physics_steps"] for c in self.screened.values())),
                              "evaluations": int(sum(c["evaluations"] for c in self.screened.values()))}}
