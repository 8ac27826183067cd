"""Smoke test of benchmarks/optimizer_throughput.py in its quick mode (numbers are not judged here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd
import pytest

pytestmark = pytest.mark.slow  # benchmark scripts: python -m pytest -m slow

SCRIPT = Path(__file__).resolve().parents[1] / "benchmarks" / "optimizer_throughput.py"


def test_quick_mode_writes_every_measurement(tmp_path):
    output = tmp_path / "throughput.csv"
    done = subprocess.run([sys.executable, str(SCRIPT), "--quick", "--output", str(output)], capture_output=True,
                          text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stderr
    table = pd.read_csv(output)
    rates = table[table["metric"] == "evals_per_s_steady"].set_index("config")["value"]
    assert set(rates.index) == {"serial×1", "processes×1", "processes×2", "dask-local×2"} and (rates > 0).all()
    speedups = table[table["metric"] == "speed-up"]["value"]
    assert len(speedups) == 2 and (speedups > 0).all()
    memory = table[table["metric"].str.startswith("peak_rss_at_")]
    assert list(memory["metric"]) == ["peak_rss_at_100", "peak_rss_at_200", "peak_rss_at_300"]
    assert (memory["value"] > 10).all()
    assert "growth_after_200" in set(table["metric"])
    store = table[table["metric"] == "size_per_1000_evals"]["value"]
    assert len(store) == 1 and 0.1 < store.iloc[0] < 100  # MB per 1000 evaluations
    assert "speed-up" in done.stdout and sorted(p.name for p in tmp_path.iterdir()) == ["throughput.csv"]


def test_reliability_quick_mode_runs_the_store_scenarios_without_a_failure(tmp_path):
    # the signal scenarios (sigterm, sigkill-workers) are tests of their own in test_optimizers_lifecycle.py
    scenarios = ["sigkill", "main-file-only", "torn-wal", "concurrent-resume"]
    script = SCRIPT.parent / "reliability_store.py"
    done = subprocess.run([sys.executable, str(script), "--quick", *(f"--scenario={s}" for s in scenarios)],
                          capture_output=True, text=True, timeout=300, cwd=tmp_path)
    assert done.returncode == 0, done.stdout + done.stderr[-2000:]
    rows = [line.split() for line in done.stdout.splitlines()[1:5]]
    assert [r[0] for r in rows] == scenarios
    assert all(r[1] == "1" and r[2] == "0" for r in rows)  # one attempt each, no failure
    assert list(tmp_path.iterdir()) == []
