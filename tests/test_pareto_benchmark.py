"""``benchmarks/pareto_comparison.py`` runs end to end in its quick mode (numbers are judged in its report)."""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

pytestmark = pytest.mark.slow  # benchmark scripts: python -m pytest -m slow

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def test_pareto_comparison_quick(tmp_path, capsys):
    sys.path.insert(0, str(BENCH))  # in this process: the environments are warm already
    try:
        import pareto_comparison
    finally:
        sys.path.remove(str(BENCH))
    out = tmp_path / "cmp"
    pareto_comparison.main(["--quick", "--quiet", "--out", str(out)])
    text = capsys.readouterr().out
    assert "Final hypervolume" in text and "ERT" in text and "attainment" in text
    for f in ("runs.csv", "final.csv", "fronts.csv", "references.csv", "report.md", "anytime.png", "ert.csv",
              "attainment.csv", "final_table.csv"):
        assert (out / f).exists(), f
    runs = pd.read_csv(out / "runs.csv")
    assert set(runs.optimizer) == {"nsga2", "pso"}
    assert (runs.groupby(["optimizer", "seed"]).size() == 5).all()
    assert runs.groupby(["optimizer", "seed"]).hypervolume.apply(lambda s: s.is_monotonic_increasing).all()
    refs = pd.read_csv(out / "references.csv").set_index("design")
    assert np.allclose(refs.loc["initial", ["energy", "rotation", "torque"]], 1.0)  # the normalisation
    # the attainment of the initial structure is the fraction of runs whose front weakly dominates (1, 1, 1)
    fronts = pd.read_csv(out / "fronts.csv")
    att = pd.read_csv(out / "attainment.csv", index_col=0)
    for name, grp in fronts.groupby("optimizer"):
        hits = [bool((g[["energy", "rotation", "torque"]] <= 1.0).all(axis=1).any()) for _, g in grp.groupby("seed")]
        assert att.loc[name, "attains_initial"] == np.mean(hits)
