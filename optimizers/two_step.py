"""The paper's two-step convergence-rate strategy (§5.3–5.4, Fig. 6) as a meta-optimiser plugin.

One total budget is split into three phases, each run by an *inner* plugin (default ``pso``) over a
subset of the parameters:

1. **pilot** — all parameters (skipped when ``pilot_history`` gives earlier runs, as the paper reused its
   19-parameter runs);
2. **step 1** — the ``top_k`` parameters (default 10) with the highest convergence rate (CR, see
   :mod:`optimizers.convergence` — our definition) of the pilot; the others at their *initial* values
   (``space.x0``, even where that lies outside the search box);
3. **step 2** — the remaining parameters plus the carry-overs, starting from step 1's best; the others at
   step 1's best.  Default carry-overs (``carry_over="paper"``): the parameter with the highest CR and the
   step-1 parameter with the lowest CR, as the paper carried over the inner Y offset (its highest CR) and
   the body height (low CR, high variance in step 1); or ``"none"``, or explicit names separated by commas.

Budget split (defaults): the pilot gets ``pilot_fraction`` = 1/3 of the budget, step 1 ``step1_fraction``
= 1/2 of the rest, step 2 the remainder; with a pilot history, steps 1 and 2 share the whole budget.
A phase ends exactly at its share: a generation of the inner optimiser is truncated there.  A phase with
fewer than ``MIN_GENERATIONS`` (3) inner generations gives a ``UserWarning`` naming the phase, its
evaluations, the inner batch size and the budget that would give every phase 3 generations; below the hard
minimum (a pilot of 3 evaluations, the fewest a CR is computed from, and one evaluation per step) the
budget is refused.

Every point asked holds the non-optimised parameters at exactly their phase's fixed values, so no
parameter moves outside its phase.  :meth:`report` gives the CR table, the groups and each phase's best.
"""

from __future__ import annotations

import warnings
from collections.abc import Mapping
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from . import registry
from .base import Optimizer, Option
from .convergence import convergence_rate
from .problem import ParameterSpace

__all__ = ["TwoStep"]

_PHASES = ("pilot", "step1", "step2")
#: Each phase's inner seed is ``seed · stride + phase index``: a prime stride keeps the phases' streams apart
#: for every run seed (any stride above the number of phases would; the value fixes the recorded runs' bits).
_PHASE_SEED_STRIDE = 7919
#: The fewest pilot evaluations a convergence rate can be computed from (the hard minimum).
_MIN_PILOT = 3
#: Fewer inner generations than this in a phase give a warning: the phase is then little more than the
#: inner optimiser's random start (a judgement, not from the paper, which ran 30–40 generations per phase).
MIN_GENERATIONS = 3


def _read_history(path: str) -> pd.DataFrame:
    p = Path(path)
    if not p.exists():
        raise ValueError(f"two-step: pilot_history {path!r} does not exist")
    return pd.read_parquet(p) if p.suffix == ".parquet" else pd.read_csv(p)


def _carry_names(option: str) -> list[str]:
    """The explicit parameter names of a ``carry_over`` option (none for ``'paper'`` / ``'none'``)."""
    option = option.strip()
    if option in ("paper", "none", ""):
        return []
    return [n.strip() for n in option.split(",") if n.strip()]


class TwoStep(Optimizer):
    """Pilot → CR ranking → step 1 (top-k) → step 2 (rest + carry-overs); options in :attr:`options`."""

    name = "two-step"
    budget_dependence = ("it splits the budget between its pilot, step 1 and step 2, so a larger budget changes "
                         "every phase")
    options = {
        "inner": Option("pso", "registered plugin that runs each phase", str),
        "top_k": Option(10, "parameters optimised in step 1 (the highest-CR ones)", int, 1),
        "pilot_fraction": Option(1 / 3, "share of the budget for the pilot run (ignored with pilot_history)",
                                 float, 0.01, 0.9),
        "step1_fraction": Option(0.5, "share of the budget after the pilot for step 1", float, 0.01, 0.99),
        "carry_over": Option("paper", "step-1 parameters optimised again in step 2: 'paper', 'none' or "
                                      "names separated by commas", str),
        "pilot_history": Option(None, "CSV/Parquet history of earlier runs over all parameters, used "
                                      "instead of a pilot", str, allow_none=True),
        "cr_pool": Option("mean", "how several pilot runs (a 'run' column) are pooled", str,
                          choices=("mean", "concat")),
    }
    libraries = ("scipy",)

    @classmethod
    def validate_options(cls, options: Mapping[str, Any]) -> dict[str, Any]:
        options = dict(options)
        inner_options = options.pop("inner_options", None) or {}
        if not isinstance(inner_options, Mapping):
            raise ValueError(f"two-step: option 'inner_options' must be a mapping of the inner plugin's options, "
                             f"got {inner_options!r}")
        config = super().validate_options(options)
        if config["inner"] == cls.name:
            raise ValueError("two-step: option 'inner' cannot be 'two-step' itself")
        inner = registry.factory(config["inner"])  # unknown names raise the registry's error
        validate = (getattr(inner, "validate_options", None)
                    or getattr(getattr(inner, "cls", None), "validate_options", None))
        if validate is not None:
            validate(dict(inner_options))
        config["inner_options"] = dict(inner_options)
        return config

    # ------------------------------------------------------------------ setup
    def _setup(self) -> None:
        c = self.config
        if self.budget is None:
            raise ValueError("two-step: a budget is required (it is split between the phases)")
        if c["top_k"] >= self.space.dim:
            raise ValueError(f"two-step: option 'top_k' must be below the number of parameters ({self.space.dim}), "
                             f"got {c['top_k']}")
        unknown = [n for n in _carry_names(c["carry_over"]) if n not in self.space.names]
        if unknown:
            raise ValueError(f"two-step: option 'carry_over' names unknown parameter(s) "
                             f"{', '.join(map(repr, unknown))}; "
                             f"valid: 'paper', 'none' or names among {', '.join(self.space.names)}")
        self.phase_budget = self._split(self.budget)
        if min(self.phase_budget["step1"], self.phase_budget["step2"]) < 1:
            raise ValueError(f"two-step: budget {self.budget} is too small: the pilot needs {_MIN_PILOT} evaluations "
                             f"and each step at least one")
        self._warn_short_phases()
        n_pilot, n1 = self.phase_budget["pilot"], self.phase_budget["step1"]
        self.phase_start = {"pilot": 0, "step1": n_pilot, "step2": n_pilot + n1}
        self.cr: pd.Series | None = None
        self.groups: dict[str, list[str]] = {}
        self.phase_best: dict[str, dict] = {}
        self.pilot_x: list[np.ndarray] = []
        self.pilot_f: list[float] = []
        self.best_x: np.ndarray | None = None
        self._asked_full: np.ndarray | None = None
        if n_pilot:
            self._enter("pilot", list(self.space.names), fixed=self.space.x0.copy(), start=self.space.x0.copy())
        else:
            history = _read_history(c["pilot_history"])
            self._rank(history)
            self._enter("step1", self.groups["step1"], fixed=self.space.x0.copy(), start=self.space.x0.copy())

    def _split(self, budget: int) -> dict[str, int]:
        """Evaluations per phase for ``budget`` (see the module docstring)."""
        c = self.config
        n_pilot = 0 if c["pilot_history"] is not None else max(_MIN_PILOT, int(round(c["pilot_fraction"] * budget)))
        rest = budget - n_pilot
        n1 = max(1, int(round(c["step1_fraction"] * rest)))
        return {"pilot": n_pilot, "step1": n1, "step2": rest - n1}

    def _warn_short_phases(self) -> None:
        """A ``UserWarning`` for each phase with fewer than :data:`MIN_GENERATIONS` inner generations (then
        the inner optimiser has barely started, and the pilot's CR ranking rests on its first random points)."""
        d, k = self.space.dim, self.config["top_k"]
        n_carry = {"paper": 2, "none": 0}.get(self.config["carry_over"].strip(),
                                              len(_carry_names(self.config["carry_over"])))
        dims = {"pilot": d, "step1": k, "step2": min(d, d - k + n_carry)}
        batch = {}
        for phase, n in self.phase_budget.items():
            if n:  # the inner plugin's batch size on a space of the phase's dimension (CMA-ES's depends on it)
                sub = ParameterSpace(self.space.names[:dims[phase]], self.space.lower[:dims[phase]],
                                     self.space.upper[:dims[phase]], self.space.x0[:dims[phase]])
                inner = registry.create(self.config["inner"], sub, 0, budget=n, **self.config["inner_options"])
                batch[phase] = len(inner.ask())
        short = [ph for ph in batch if self.phase_budget[ph] < MIN_GENERATIONS * batch[ph]]
        if not short:
            return
        enough = self.budget
        while any(self._split(enough)[ph] < MIN_GENERATIONS * batch[ph] for ph in batch):
            enough += 1
        for ph in short:
            warnings.warn(f"two-step: phase {ph!r} gets {self.phase_budget[ph]} evaluations, "
                          f"{self.phase_budget[ph] / batch[ph]:.2g} generations of the inner {self.config['inner']!r} "
                          f"(popsize {batch[ph]}); a budget of {enough} gives every phase {MIN_GENERATIONS} "
                          "generations",
                          UserWarning, stacklevel=4)

    def _enter(self, phase: str, names: list[str], fixed: np.ndarray, start: np.ndarray) -> None:
        sp = self.space
        idx = [sp.names.index(n) for n in sp.names if n in names]  # keep the space's order
        self.phase = phase
        self.dims = np.array(idx, dtype=int)
        self.fixed = np.asarray(fixed, dtype=float).copy()
        sub = ParameterSpace(tuple(sp.names[i] for i in idx), sp.lower[idx], sp.upper[idx], np.asarray(start)[idx])
        seed = self.seed * _PHASE_SEED_STRIDE + _PHASES.index(phase)  # distinct, reproducible stream per phase
        self.inner = registry.create(self.config["inner"], sub, seed, budget=self.phase_budget[phase],
                                     **self.config["inner_options"])
        self.phase_told = 0

    def _rank(self, history: pd.DataFrame) -> None:
        runs = [g for _, g in history.groupby("run")] if "run" in history.columns else history
        self.cr = convergence_rate(runs, self.space, pool=self.config["cr_pool"]).sort_values(ascending=False,
                                                                                               kind="stable")
        ranked = list(self.cr.index)
        step1 = ranked[: self.config["top_k"]]
        carry_opt = self.config["carry_over"].strip()
        if carry_opt == "paper":
            carry = [step1[0], step1[-1]] if len(step1) > 1 else [step1[0]]
        elif carry_opt == "none" or carry_opt == "":
            carry = []
        else:
            # names checked in _setup; a name that the ranking did not put in step 1 is a step-2 parameter
            # anyway, so it is optimised in step 2 either way and nothing fails after the pilot
            carry = [n for n in _carry_names(carry_opt) if n in step1]
        rest = [n for n in ranked if n not in step1]
        self.groups = {"step1": step1, "step2": rest + [n for n in carry if n not in rest], "carry_over": carry}

    # ------------------------------------------------------------------ ask / tell over the full space
    def _ask(self) -> np.ndarray:  # not used: ask() is overridden (points may sit outside the box)
        raise NotImplementedError

    def _tell(self, units, fitnesses) -> None:  # not used: tell() is overridden
        raise NotImplementedError

    def ask(self) -> list[np.ndarray]:
        if self._asked_full is not None:
            raise RuntimeError("two-step: ask() called twice without tell() in between")
        remaining = self.phase_budget[self.phase] - self.phase_told
        sub = self.inner.ask()[:remaining]
        full = np.tile(self.fixed, (len(sub), 1))
        full[:, self.dims] = np.asarray(sub)
        self._asked_sub, self._asked_full = sub, full
        return [row.copy() for row in full]

    def tell(self, xs, fitnesses) -> None:
        if self._asked_full is None:
            raise RuntimeError("two-step: tell() without a preceding ask()")
        f = self._checked_tell(xs, fitnesses, self._asked_full)
        n = len(f)
        full, sub = self._asked_full[:n], self._asked_sub[:n]
        self._asked_full = None
        self.inner.tell(sub, f)
        if self.phase == "pilot":
            self.pilot_x.extend(full)
            self.pilot_f.extend(f.tolist())
        i = int(np.argmin(f))
        pb = self.phase_best.get(self.phase)
        if pb is None or f[i] < pb["fitness"]:
            self.phase_best[self.phase] = {"fitness": float(f[i]), "x": full[i].copy()}
        if f[i] < self.best_fitness:
            self.best_fitness, self.best_x = float(f[i]), full[i].copy()
        self.n_told += n
        self.phase_told += n
        if self.phase_told >= self.phase_budget[self.phase]:
            self._next_phase()

    def _next_phase(self) -> None:
        if self.phase == "pilot":
            hist = pd.DataFrame(np.array(self.pilot_x), columns=list(self.space.names))
            hist["fitness"] = self.pilot_f
            self._rank(hist)
            self._enter("step1", self.groups["step1"], fixed=self.space.x0.copy(), start=self.space.x0.copy())
        elif self.phase == "step1":
            best = self.phase_best["step1"]["x"]
            self._enter("step2", self.groups["step2"], fixed=best, start=best)
        else:
            self.phase = "done"

    def recommend(self) -> np.ndarray:
        if self.best_x is None:
            raise RuntimeError("two-step: nothing has been told yet")
        return self.best_x.copy()

    # ------------------------------------------------------------------ reporting
    def report(self) -> dict:
        """The CR table, the parameter groups, each phase's best and the evaluation ranges of the phases."""
        names = self.space.names
        return {
            "convergence_rate": None if self.cr is None else {k: float(v) for k, v in self.cr.items()},
            "groups": self.groups,
            "phase_best": {ph: {"fitness": b["fitness"], "parameters": dict(zip(names, b["x"].tolist()))}
                           for ph, b in self.phase_best.items()},
            "phase_evaluations": {ph: [self.phase_start[ph], self.phase_start[ph] + self.phase_budget[ph]]
                                  for ph in _PHASES if self.phase_budget[ph] > 0},
        }

    def __repr__(self) -> str:
        return (f"TwoStep(inner={self.config['inner']!r}, top_k={self.config['top_k']}, "
                f"phase={getattr(self, 'phase', None)!r})")


def phase_of(evaluation_index: int, report: dict) -> str:
    """Which phase an evaluation index of a two-step run belongs to."""
    for ph, (lo, hi) in report["phase_evaluations"].items():
        if lo <= evaluation_index < hi:
            return ph
    return "?"

