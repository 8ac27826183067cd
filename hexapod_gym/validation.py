"""The paper's 54-scenario validation (§5.5, Fig. 9): original against another structure, paired t-tests.

Both structures walk every scenario of ``VALIDATION_GRID`` (slopes −40…40° step 10° × payloads 0…2.5 kg
step 0.5 kg); raw (not normalised) objectives are compared pairwise with scipy's paired t-test.  As in the
paper, energy is also compared after removing the direct effect of the slope, ``f_E − c·slope_deg``, with
the paper's c = 39 J/m per degree and with ``c`` fitted by least squares to the original structure's
energies (ours); in a *paired* test the slope term cancels, so this only changes the distributions
(Fig. 9a), not the p-value.  Scenarios where either structure fails (falls, diverges, or does
not walk: progress below ``objectives.MIN_PROGRESS``) are left out of the tests, and counted; the fit uses
every scenario the original walks, so ``c`` does not depend on the candidate.
"""

from __future__ import annotations

import multiprocessing as mp
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass

import numpy as np
import pandas as pd
from scipy import stats

from ._validate import integer
from .fitness import EvaluationSettings, scenario_objectives
from .morphology import Morphology
from .scenarios import VALIDATION_GRID

__all__ = ["PAPER_SLOPE_COEFFICIENT", "ValidationResult", "validate"]

#: The paper's linear slope normalisation of the energy [J/m per degree] (§5.5).
PAPER_SLOPE_COEFFICIENT = 39.0
_COMPARED = ("energy", "energy_norm_paper", "energy_norm_fitted", "torque", "rotation")


def _objectives(args) -> dict:
    morphology, scenario, settings = args
    d = scenario_objectives(morphology, scenario, settings).as_dict()
    d.update(slope_deg=scenario.slope_deg, payload_kg=scenario.payload_kg)
    return d


@dataclass
class ValidationResult:
    table: pd.DataFrame  #: one row per (structure, scenario) with every objective
    tests: pd.DataFrame  #: one row per compared objective: means, change %, t, p, n
    fitted_slope_coefficient: float  #: c fitted to the original structure [J/m per degree]
    #: Per scenario (grid order): both structures walked it, so the tests compare it.
    compared: np.ndarray

    @property
    def excluded(self) -> int:
        """Scenarios left out because a structure failed (fell, diverged or made no progress)."""
        return int((~self.compared).sum())


def validate(candidate, original=None, scenarios=VALIDATION_GRID, settings: EvaluationSettings = EvaluationSettings(),
             n_workers: int = 1, progress: bool = False) -> ValidationResult:
    """Run both structures on every scenario and test the paired differences.

    ``progress``: a tqdm bar on stderr over the 2 × len(scenarios) simulations.
    """
    n_workers = integer("n_workers", n_workers, 1)  # the one rule: 2.0 is refused, as by minimize
    if not isinstance(settings, EvaluationSettings):
        raise ValueError(f"settings must be a hexapod_gym.EvaluationSettings, got {type(settings).__name__} "
                         f"{settings!r}")
    cand = Morphology.coerce(candidate)
    orig = Morphology.coerce(original)
    scenarios = tuple(scenarios)
    jobs = [(m, s, settings) for m in (orig, cand) for s in scenarios]
    from tqdm.auto import tqdm

    bar = tqdm(total=len(jobs), unit="scenario", desc="validate (original, then candidate)", disable=not progress)
    with bar:
        if n_workers > 1:
            with ProcessPoolExecutor(n_workers, mp_context=mp.get_context("spawn")) as ex:
                rows = []
                for row in ex.map(_objectives, jobs, chunksize=1):
                    rows.append(row)
                    bar.update(1)
        else:
            rows = []
            for j in jobs:
                rows.append(_objectives(j))
                bar.update(1)
    table = pd.DataFrame(rows)
    table.insert(0, "structure", ["original"] * len(scenarios) + ["candidate"] * len(scenarios))
    o = table[table.structure == "original"].reset_index(drop=True)
    c = table[table.structure == "candidate"].reset_index(drop=True)
    walked_o = ~(o.fell | o.diverged | o.no_progress).to_numpy()
    ok = walked_o & ~(c.fell | c.diverged | c.no_progress).to_numpy()
    # the slope coefficient is the original structure's own (every scenario it walks), so it does not depend
    # on which candidate it is compared with
    fit = np.polyfit(o.slope_deg[walked_o], o.energy[walked_o], 1)[0] if walked_o.sum() >= 2 else float("nan")
    for frame in (o, c):
        frame["energy_norm_paper"] = frame.energy - PAPER_SLOPE_COEFFICIENT * frame.slope_deg
        frame["energy_norm_fitted"] = frame.energy - fit * frame.slope_deg
    table = pd.concat([o, c], ignore_index=True)
    tests = []
    for name in _COMPARED:
        a, b = o[name][ok].to_numpy(float), c[name][ok].to_numpy(float)
        res = stats.ttest_rel(b, a) if len(a) >= 2 else None
        tests.append(dict(objective=name, mean_original=a.mean() if len(a) else np.nan,
                          mean_candidate=b.mean() if len(b) else np.nan,
                          median_original=np.median(a) if len(a) else np.nan,
                          median_candidate=np.median(b) if len(b) else np.nan,
                          change_percent=100 * (b.mean() / a.mean() - 1) if len(a) and a.mean() != 0 else np.nan,
                          t=res.statistic if res else np.nan, p=res.pvalue if res else np.nan, n=int(len(a))))
    return ValidationResult(table, pd.DataFrame(tests), float(fit), ok)

