"""Every benchmark script runs end to end in its quick mode (the numbers are judged in the README, not here)."""

from __future__ import annotations

import subprocess
import sys
from pathlib import Path

import pandas as pd

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _run(script, *args, cwd):
    done = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True, text=True,
                          timeout=600, cwd=cwd)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_simulation_speed_quick(tmp_path):
    out = tmp_path / "speed.csv"
    text = _run("simulation_speed.py", "--quick", "--out", str(out), cwd=tmp_path)
    table = pd.read_csv(out).set_index("metric")
    for metric in ("simulate_over_raw_replay[slope+0]", "env_step_over_raw_replay[slope+30]",
                   "env_step_with_frame_over_raw_replay[slope-30]",
                   "three_scenario_set_s", "model_build_s", "peak_rss_mb", "peak_rss_mb[rollout]",
                   "evaluations_per_s[processesx2]",
                   "evaluations_per_s[dask-localx2]"):
        assert table.loc[metric, "median"] > 0, metric
    assert "three_scenario_set_s" in text
    # the batch rows: batched evaluation against its limit, the vector envs (all measured in one run)
    for metric in ("evaluations_per_s[generation4:serialx1]", "evaluations_per_s[generation4:batchedx2]",
                   "evaluations_per_s[generation4:processesx2]", "peak_rss_mb[generation4:processesx2]",
                   "raw_rollout_steps_per_s[generation4:threads2]", "ratio[generation4:batchedx2/limit threads2]",
                   "vector_steps_per_s[N2:nativex2]", "ratio[vector N2:nativex2/raw threads2]"):
        assert table.loc[metric, "median"] > 0, metric
    assert table.loc["identical_fitness[generation4:all executors]", "median"] == 1.0


def test_optimizer_comparison_and_paper_reproduction_quick(tmp_path):
    cmp = tmp_path / "cmp"
    text = _run("optimizer_comparison.py", "--quick", "--quiet", "--out", str(cmp), cwd=tmp_path)
    assert "Final best fitness" in text and "win rate" in text
    for f in ("runs.csv", "final.csv", "report.md", "fixed_budget.png", "ecdf.png", "win_rates.csv", "ert.csv"):
        assert (cmp / f).exists(), f
    runs = pd.read_csv(cmp / "runs.csv")
    assert set(runs.optimizer) == {"pso", "cmaes", "ga", "two-step", "random", "ng:NGOpt", "ng:DE"}
    assert (runs.groupby(["optimizer", "seed"]).size() == 10).all()
    assert (runs.groupby(["optimizer", "seed"]).best_so_far.apply(lambda s: s.is_monotonic_decreasing)).all()
    info = list((cmp / "iohprofiler").glob("*/*.info"))
    assert len(info) == 7 and "DIM = 19" in info[0].read_text()

    rep = tmp_path / "repro"
    text = _run("paper_reproduction.py", "--quick", "--comparison", str(cmp), "--out", str(rep), cwd=tmp_path)
    assert "Table 8 analog" in text and "paired t-tests" in text
    t8 = pd.read_csv(rep / "table8.csv")
    assert list(t8.structure) == ["initial", "paper_two_step_120x40", "ours"]
    assert abs(t8.fitness.iloc[0] - 12.0) < 1e-9
    assert (rep / "validation.png").exists()


def test_robustness_sweep_and_cycle_period_quick(tmp_path):
    text = _run("robustness_sweep.py", "--quick", cwd=tmp_path)
    assert "20 morphologies" in text and "PROBLEM" not in text
    text = _run("choose_cycle_period.py", "--lo", "1.0", "--hi", "1.1", cwd=tmp_path)
    assert "chosen cycle period: 1.05 s" in text
