"""The RL scripts in their quick forms (slow: each trains small policies): the baselines' tables, the co-design
example, and the IQM and bootstrap formulas against their definitions."""

from __future__ import annotations

import importlib.util
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

ROOT = Path(__file__).resolve().parents[1]
needs_sb3 = pytest.mark.skipif(importlib.util.find_spec("stable_baselines3") is None,
                               reason="the rl extra (stable-baselines3, torch) is not installed")


def _run(path, *args, cwd):
    done = subprocess.run([sys.executable, str(ROOT / path), *args], capture_output=True, text=True, timeout=900,
                          cwd=cwd)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def _stats():
    sys.path.insert(0, str(ROOT / "benchmarks"))
    try:
        import rl_baselines
    finally:
        sys.path.remove(str(ROOT / "benchmarks"))
    return rl_baselines


def test_iqm_is_the_mean_of_the_middle_half_and_the_bootstrap_is_stratified():
    from scipy.stats import trim_mean

    rl = _stats()
    rng = np.random.default_rng(0)
    for n in (4, 5, 8, 10, 13):
        x = rng.normal(size=n)
        assert rl.iqm(x) == pytest.approx(trim_mean(x, 0.25))
    assert rl.iqm([0, 1, 2, 3, 100]) == 2.0  # floor(5/4) = 1 cut from each end
    assert rl.bootstrap_ci([np.full(5, 0.3)]) == (0.3, 0.3)
    a, b = np.zeros(5), np.ones(5)  # stratified: every resample keeps five runs of each task, IQM of all ten
    lo, hi = rl.bootstrap_ci([a, b])
    assert lo == hi == 0.5
    lo, hi = rl.bootstrap_ci([rng.normal(size=20)])
    assert lo < 0 < hi and rl.bootstrap_ci([rng.normal(size=20)], seed=3) != (lo, hi)


@pytest.mark.slow
@needs_sb3
def test_rl_baselines_quick_writes_curves_tables_and_the_morphology_split(tmp_path):
    text = _run("benchmarks/rl_baselines.py", "--quick", "--out", str(tmp_path / "rl"), cwd=tmp_path)
    out = tmp_path / "rl"
    for name in ("curves.csv", "curves.png", "final_returns.csv", "summary.csv", "morphology.csv", "report.md"):
        assert (out / name).exists(), name
    finals = pd.read_csv(out / "final_returns.csv")
    assert len(finals) == 2 * 2 * 2 and (finals.built_in_return == -3.0).all()  # algos × scenarios × seeds
    assert np.allclose(finals.improvement, finals.final_return + 3.0)
    summary = pd.read_csv(out / "summary.csv")
    task = summary[summary.scenario == "flat"].iloc[0]
    assert task.ci95_low <= task.iqm_improvement <= task.ci95_high
    morph = pd.read_csv(out / "morphology.csv")
    assert set(morph.set) == {"train", "test"}
    assert "Morphology-conditioned PPO" in text and "iqm_improvement" in text


@pytest.mark.slow
@needs_sb3
def test_co_design_quick_reproduces_its_winners_scores(tmp_path):
    _run("examples/co_design.py", "--quick", "--out", str(tmp_path / "co"), cwd=tmp_path)
    log = pd.read_csv(tmp_path / "co" / "evaluations.csv")
    summary = pd.read_csv(tmp_path / "co" / "summary.csv").set_index("body")
    assert len(log) == 2 * 2 * 3  # two searches × two generations × three candidates
    # each winner scored again gives the score its search saw (the fine-tuning is deterministic)
    assert summary.loc["built-in gait", "built_in_return"] == log[log.search == "built-in gait"].score.max()
    assert summary.loc["co-design", "finetuned_policy_return"] == log[log.search == "co-design"].score.max()
    assert summary.loc["initial", "built_in_return"] == -3.0
    # and a second run gives the same candidates and scores (CMA-ES is seeded, not from the clock)
    _run("examples/co_design.py", "--quick", "--out", str(tmp_path / "co2"), cwd=tmp_path)
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "co2" / "evaluations.csv"), log)


def test_rl_tuning_names_its_variants_when_asked_for_another():
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "rl_tuning.py"), "ppo_fast", "100", "1000"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and "ppo_base, ppo_big, ppo_big_slow, ppo_big_kl, sac_base" in done.stderr
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "rl_tuning.py"), "sac_base", "100", "2.5"],
                          capture_output=True, text=True, timeout=120)
    assert done.returncode != 0 and done.stderr.strip().splitlines()[-1].startswith("rl_tuning.py: STEPS must be")


@pytest.mark.slow
@needs_sb3
def test_an_rl_tuning_run_is_the_same_twice_and_has_its_eleven_points(tmp_path):
    import json

    runs = [json.loads(_run("benchmarks/rl_tuning.py", "sac_base", "100", "600", cwd=tmp_path)) for _ in range(2)]
    assert runs[0]["curve"] == runs[1]["curve"] and len(runs[0]["curve"]) == 11
    # a training return once the first 245-step episode has ended
    assert [p[2] is None for p in runs[0]["curve"]] == [p[0] < 245 for p in runs[0]["curve"]]
