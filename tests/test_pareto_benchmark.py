"""``benchmarks/pareto_comparison.py`` runs end to end in its quick mode (numbers are judged in the README)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def test_pareto_comparison_quick(tmp_path):
    out = tmp_path / "cmp"
    done = subprocess.run([sys.executable, str(BENCH / "pareto_comparison.py"), "--quick", "--quiet", "--out", str(out)],
                          capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    assert "Final hypervolume" in done.stdout and "ERT" in done.stdout and "attainment" in done.stdout
    for f in ("runs.csv", "final.csv", "fronts.csv", "references.csv", "report.md", "anytime.png", "ert.csv",
              "attainment.csv", "final_table.csv"):
        assert (out / f).exists(), f
    runs = pd.read_csv(out / "runs.csv")
    assert set(runs.optimizer) == {"nsga2", "mo-random", "pso"}
    assert (runs.groupby(["optimizer", "seed"]).size() == 6).all()
    assert runs.groupby(["optimizer", "seed"]).hypervolume.apply(lambda s: s.is_monotonic_increasing).all()
    refs = pd.read_csv(out / "references.csv").set_index("design")
    assert np.allclose(refs.loc["initial", ["energy", "rotation", "torque"]], 1.0)  # the normalisation
    # the attainment of the initial structure is the fraction of runs whose front weakly dominates (1, 1, 1)
    fronts = pd.read_csv(out / "fronts.csv")
    att = pd.read_csv(out / "attainment.csv", index_col=0)
    for name, grp in fronts.groupby("optimizer"):
        hits = [bool((g[["energy", "rotation", "torque"]] <= 1.0).all(axis=1).any()) for _, g in grp.groupby("seed")]
        assert att.loc[name, "attains_initial"] == np.mean(hits)
