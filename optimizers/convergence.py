"""Convergence rate (CR) of each parameter from an optimisation history (paper §5.3).

The paper ranks parameters by the "convergence rate" of its ref. [22] ("how much the parameter converges
towards the optimum during the optimisation as a function of the fitness value") without a formula.
**Our definition** (ours: the paper gives no formula): scale every evaluated point to [0, 1] by the search
limits, take the best point found ``x*``, and let

    CR_i = Spearman rank correlation between |x_i − x*_i| and the fitness, over the evaluated points.

A parameter whose distance to the optimum explains the fitness (the closer, the better) has converged
and matters: CR near 1.  A parameter the fitness does not care about wanders freely: CR near 0.  This
matches the paper's description — convergence towards the optimum as a function of fitness — and its
observation that low-CR parameters show a high variance across runs.  A parameter that never varied in
the history has no measurable CR and gets 0.

Several pilot runs (the paper reused its earlier 19-parameter runs) are pooled by ``pool``:

* ``"mean"`` (default): the CR of each run, with its own ``x*``, averaged over runs;
* ``"concat"``: distances to each run's own ``x*``, concatenated, one rank correlation.
"""

from __future__ import annotations

from collections.abc import Sequence

import numpy as np
import pandas as pd
from scipy.stats import spearmanr

from .problem import ParameterSpace

__all__ = ["convergence_rate"]


def _distances(history: pd.DataFrame, space: ParameterSpace) -> tuple[np.ndarray, np.ndarray]:
    missing = [n for n in (*space.names, "fitness") if n not in history.columns]
    if missing:
        raise ValueError(f"history lacks column(s) {', '.join(missing)}")
    x = space.to_unit(history[list(space.names)].to_numpy(dtype=float))
    f = history["fitness"].to_numpy(dtype=float)
    if len(f) < 3:
        raise ValueError(f"a convergence rate needs at least 3 evaluations, the history has {len(f)}")
    best = x[int(np.argmin(f))]
    return np.abs(x - best), f


def _spearman_columns(d: np.ndarray, f: np.ndarray) -> np.ndarray:
    out = np.zeros(d.shape[1])
    for i in range(d.shape[1]):
        if np.ptp(d[:, i]) == 0 or np.ptp(f) == 0:
            continue  # no variation: no measurable convergence
        rho = spearmanr(d[:, i], f).statistic
        out[i] = 0.0 if not np.isfinite(rho) else float(rho)
    return out


def convergence_rate(history: pd.DataFrame | Sequence[pd.DataFrame], space: ParameterSpace,
                     pool: str = "mean") -> pd.Series:
    """CR per parameter (a Series indexed by ``space.names``, in that order), see the module docstring.

    ``history``: one optimisation history (columns: every name of ``space`` and ``fitness``) or a list of
    them (pilot runs to pool).
    """
    runs = [history] if isinstance(history, pd.DataFrame) else list(history)
    if not runs:
        raise ValueError("no history given")
    if pool not in ("mean", "concat"):
        raise ValueError(f"pool {pool!r} is unknown; valid: 'mean', 'concat'")
    parts = [_distances(h, space) for h in runs]
    if pool == "mean" or len(parts) == 1:
        cr = np.mean([_spearman_columns(d, f) for d, f in parts], axis=0)
    else:
        cr = _spearman_columns(np.vstack([d for d, _ in parts]), np.concatenate([f for _, f in parts]))
    return pd.Series(cr, index=list(space.names), name="convergence_rate")
