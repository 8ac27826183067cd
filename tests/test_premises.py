"""A design the project reports as optimal follows its gait: the paper's premises, checked on the shipped files."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pandas as pd
import pytest

from hexapod_gym.diagnostics import MAX_SATURATED, MIN_LIFTOFF
from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import Morphology
from hexapod_gym.morphology_io import load_morphology_file
from hexapod_gym.scenarios import PAPER_SET

ROOT = Path(__file__).resolve().parents[1]
MAIN_JOB = ROOT / "benchmarks" / "reference" / "main-job"


def test_the_shipped_main_job_optimum_follows_its_gait_on_every_optimisation_scenario():
    """Simulated anew (not read from the file): its drives stay below their limit and its feet lift; and the
    summary's recorded premises are the ones the simulation gives."""
    summary = json.loads((MAIN_JOB / "summary.json").read_text())
    after = {row["scenario"]: row for row in summary["objectives_after"]}
    result = evaluate(load_morphology_file(MAIN_JOB / "summary.json"), PAPER_SET)
    for ws in PAPER_SET:
        obj = result.objectives[ws.name]
        assert obj.saturated <= MAX_SATURATED, (ws.name, obj.saturated)
        assert obj.liftoff >= MIN_LIFTOFF, (ws.name, obj.liftoff)
        recorded = after[ws.name]
        assert recorded["saturated"] == pytest.approx(obj.saturated, abs=1e-12)
        assert recorded["liftoff"] == pytest.approx(obj.liftoff, abs=1e-12)
    assert result.multi_fitness == pytest.approx(summary["best_fitness"], rel=1e-12)


def test_the_history_records_every_evaluation_s_premises():
    """Each row of the shipped main-job history carries, per scenario, the saturated fraction and the lift-off."""
    h = pd.read_csv(MAIN_JOB / "history.csv")
    for ws in PAPER_SET:
        for col in (f"{ws.name}.saturated", f"{ws.name}.liftoff"):
            assert col in h.columns and h[col].notna().any(), col
    best = h.loc[h.fitness.idxmin()]
    assert all(best[f"{ws.name}.saturated"] <= MAX_SATURATED for ws in PAPER_SET)


def test_a_drive_at_its_limit_costs_fitness_through_the_dexterity_objective():
    """A high step uphill saturates the drives: counted as positions the foot cannot follow (f_d > 0), not under the
    IK-only reading, and the fitness differs by exactly that term."""
    tall = Morphology(trajectory_height=0.09)
    s = EvaluationSettings(measured_cycles=1)
    both = evaluate(tall, ["uphill30"], s)
    ik_only = evaluate(tall, ["uphill30"], EvaluationSettings(measured_cycles=1, dexterity_counts="ik"))
    a, b = both.objectives["uphill30"], ik_only.objectives["uphill30"]
    assert a.saturated > 0.5 and a.dexterity > 0 and b.dexterity == 0
    assert both.fitness["uphill30"] - ik_only.fitness["uphill30"] == pytest.approx(a.dexterity, rel=1e-9)


def test_the_vector_env_counts_a_saturated_leg_step_for_step_as_the_env_does():
    """A design whose drives saturate: the native vector env's rewards equal the single env's, step for step, and
    their sum is minus the fitness with its dexterity term (the saturated legs)."""
    s, m = EvaluationSettings(measured_cycles=1), Morphology(trajectory_height=0.09)
    env = gym.make("Szabadka3-Uphill30-v0", settings=s, trace_in_info=False)
    env.reset(seed=0, options={"morphology": m})
    single, done = [], False
    while not done:
        _, r, terminated, truncated, info = env.step(np.zeros(24))
        single.append(r)
        done = terminated or truncated
    venv = gym.make_vec("Szabadka3-Uphill30-v0", num_envs=2, vectorization_mode="vector_entry_point", settings=s,
                        trace_in_info=False)
    venv.reset(seed=0, options={"morphology": [m, Morphology()]})
    vector = [venv.step(np.zeros((2, 24)))[1][0] for _ in single]
    assert vector == single
    assert info["objectives"]["dexterity"] > 0 and "saturated" in info["flags"]
    assert sum(single) == pytest.approx(-info["fitness"], rel=1e-12)


@pytest.mark.slow
def test_paper_claims_quick_writes_its_table(tmp_path):
    """``benchmarks/paper_claims.py --quick``: a table of claims, each with the paper's value, ours and a verdict."""
    done = subprocess.run([sys.executable, str(ROOT / "benchmarks" / "paper_claims.py"), "--quick", "--workers", "1",
                           "--out", str(tmp_path)], capture_output=True, text=True, timeout=900, cwd=tmp_path)
    assert done.returncode == 0, done.stderr[-2000:]
    table = pd.read_csv(tmp_path / "claims.csv")
    assert list(table.columns) == ["claim", "section", "paper", "ours", "agrees", "cause"]
    assert len(table) >= 30 and set(table.agrees) <= {"yes", "no", "roughly", "same sign", "partly",
                                                      "improves, p ≥ 1e-12"}
    assert table.claim.str.contains("slope coefficient").any() and table.claim.str.contains("Table 8").any()
    assert "raw `mj_step` rate" in (tmp_path / "report.md").read_text()
