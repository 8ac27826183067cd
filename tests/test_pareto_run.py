"""``hexapod-gym pareto``: the run directory (front, hypervolume, references, figures) and ``--resume``."""

from __future__ import annotations

import json
import sqlite3
import time

import pandas as pd
import pytest

from hexapod_gym.app.cli import main
from hexapod_gym.morphology import PARAMETER_NAMES
from optimizers.multiobjective import dominates, hypervolume

TINY = ["--budget", "6", "--population", "4", "--scenario", "flat", "--cycles", "1", "--executor", "serial",
        "--quiet"]
OBJECTIVES = ["energy", "rotation", "torque"]


def test_pareto_writes_the_front_the_hypervolume_and_the_references(tmp_path, capsys):
    optimum = tmp_path / "summary.json"  # an optimize run's summary: its best parameters are marked
    optimum.write_text(json.dumps({"best_parameters": {"body_height": {"value": 0.1, "unit": "m"}}}))
    run = tmp_path / "run"
    assert main(["pareto", *TINY, "--out", str(run), "--optimum", str(optimum)]) == 0
    assert "non-dominated designs" in capsys.readouterr().out
    for name in ("config.json", "store.sqlite", "history.csv", "history.parquet", "front.csv", "front.parquet",
                 "hypervolume.csv", "references.csv", "summary.json", "hypervolume.png", "front.png",
                 "design_least_energy.png", "design_least_rotation.png", "design_knee.png"):
        assert (run / name).exists(), name
    history = pd.read_csv(run / "history.csv", index_col="eval")
    front = pd.read_csv(run / "front.csv", index_col="eval")
    refs = pd.read_csv(run / "references.csv")
    summary = json.loads((run / "summary.json").read_text())
    initial = refs.set_index("design").loc["initial", OBJECTIVES].to_numpy(float)
    assert initial == pytest.approx([1.0, 1.0, 1.0], abs=1e-12)  # one flat scenario: each Eq. 12 term is 1
    # the front is exactly the non-dominated evaluations, with every parameter by name
    F = history[OBJECTIVES].to_numpy()
    brute = [i for i in range(len(F)) if not any(dominates(F[j], F[i]) for j in range(len(F)))]
    assert sorted(front.index) == sorted(history.index[brute])
    assert set(PARAMETER_NAMES) <= set(front.columns) and len(history) == 6
    # the hypervolume after each evaluation: non-decreasing, ending at the front's (objectives / initial, ref 1.1)
    hv = pd.read_csv(run / "hypervolume.csv")
    assert list(hv.n_evaluations) == list(range(1, 7)) and hv.hypervolume.is_monotonic_increasing
    last = hypervolume(front[OBJECTIVES].to_numpy() / initial, [1.1] * 3)
    assert hv.hypervolume.iloc[-1] == pytest.approx(last) == pytest.approx(summary["hypervolume"])
    assert hv.hypervolume.iloc[0] == pytest.approx(hypervolume(F[:1] / initial, [1.1] * 3))
    # the initial structure, the six Table 7 structures and the given optimum, each checked against the front
    assert list(refs.design) == ["initial", "paper_all_80x30", "paper_all_120x40", "paper_two_step_first_80x30",
                                 "paper_two_step_first_120x40", "paper_two_step_second_80x30",
                                 "paper_two_step_second_120x40", "eq12_optimum"]
    for _, row in refs.iterrows():
        r = row[OBJECTIVES].to_numpy(float)
        assert row.dominated_by_front == any(dominates(f, r) for f in front[OBJECTIVES].to_numpy())
    # the picks: least energy and least rotation on the front; the knee a front point
    assert summary["picked"]["least_energy"]["eval"] == int(front.energy.idxmin())
    assert summary["picked"]["least_rotation"]["eval"] == int(front.rotation.idxmin())
    assert summary["picked"]["knee"]["eval"] in set(front.index)


def test_pareto_resume_finishes_an_interrupted_run_without_repeating_an_evaluation(tmp_path, monkeypatch, capsys):
    from hexapod_gym.app.mo_problem import HexapodMOProblem

    batch, calls = HexapodMOProblem.evaluate_batch, []

    def interrupted(self, points, *, threads=1):  # Ctrl-C in the second generation (a batch of 4)
        if calls:
            raise KeyboardInterrupt
        calls.extend(points)
        time.sleep(3.0)  # a first session of 3 s at least: the summary's wall time must count it
        return batch(self, points, threads=threads)

    run = tmp_path / "run"
    argv = ["pareto", *TINY, "--no-figures", "--out", str(run)]
    monkeypatch.setattr(HexapodMOProblem, "warm_up", lambda self: None)  # only the run's evaluations are counted
    monkeypatch.setattr(HexapodMOProblem, "evaluate_batch", interrupted)
    assert main(argv) == 130
    with sqlite3.connect(run / "store.sqlite") as con:
        assert con.execute("select count(*) from evaluations").fetchone()[0] == 4
    assert main(["pareto", "--resume", str(run), "--seed", "20"]) == 2  # --resume takes the run's config
    assert "--seed cannot be given with it (only --executor and --workers may" in capsys.readouterr().err
    calls.clear()
    monkeypatch.setattr(HexapodMOProblem, "evaluate_batch",
                        lambda self, points, threads=1: (calls.extend(points), batch(self, points, threads=threads))[1])
    # where the evaluations run may change on --resume (as for optimize), and the config records it
    assert main(["pareto", "--resume", str(run), "--executor", "batched", "--workers", "2", "--quiet",
                 "--no-figures"]) == 0
    config = json.loads((run / "config.json").read_text())
    assert (config["executor"], config["workers"]) == ("batched", 2)
    summary = json.loads((run / "summary.json").read_text())
    assert summary["wall_time_s"] >= 3.0  # both sessions, as optimize's summary
    assert len(calls) == 6 - 4 + 7  # the 2 missing evaluations, then the 7 reference designs
    with sqlite3.connect(run / "store.sqlite") as con:
        assert con.execute("select count(distinct eval) from evaluations").fetchone()[0] == 6
    assert len(pd.read_csv(run / "front.csv")) >= 1


@pytest.mark.parametrize("argv, message", [
    (["pareto", "--objective", "energy"], "--objective: give two or more distinct names"),
    (["pareto", "--objective", "energy", "--objective", "speed"], "--objective: give two or more distinct names"),
    (["pareto", "--optimizer", "simplex"], "unknown optimiser 'simplex'"),
    (["pareto", "--budget", "0"], "argument --budget: must be an integer in [1, inf]"),
    (["pareto", "--optimum", "/no/such/summary.json"], "does not exist"),
    (["pareto", "--resume", "/no/such/run"], "is not a run directory"),
])
def test_pareto_bad_arguments_are_one_line_errors(argv, message, capsys, tmp_path):
    assert main([*argv, "--out", str(tmp_path / "r")] if "--resume" not in argv else argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1


def test_pareto_has_help(capsys):
    with pytest.raises(SystemExit) as exc:
        main(["pareto", "--help"])
    assert exc.value.code == 0 and "usage: hexapod-gym pareto" in capsys.readouterr().out


def test_pareto_on_two_threads_evaluates_each_generation_as_one_batch(tmp_path, monkeypatch):
    """The default (batched) executor hands the multi-objective problem each generation in one ``evaluate_batch``
    call on the ``--workers`` threads, as it does the scalar problem."""
    from hexapod_gym.app.mo_problem import HexapodMOProblem

    calls = []
    batch = HexapodMOProblem.evaluate_batch

    def recording(self, points, *, threads=1):
        calls.append((len(points), threads))
        return batch(self, points, threads=threads)

    monkeypatch.setattr(HexapodMOProblem, "evaluate_batch", recording)
    argv = ["pareto", "--budget", "8", "--population", "4", "--scenario", "flat", "--cycles", "1", "--workers", "2",
            "--quiet", "--no-figures", "--out", str(tmp_path / "run")]
    assert main(argv) == 0
    # the warm-up (the initial structure), the two generations, then the reference designs, also as one batch
    assert calls == [(1, 1), (4, 2), (4, 2), (7, 2)], calls
    assert len(pd.read_csv(tmp_path / "run" / "history.csv")) == 8


def test_the_pareto_command_line_parses_into_the_config_code_builds(tmp_path):
    from hexapod_gym.app.cli import build_parser
    from hexapod_gym.app.config import ParetoConfig
    from hexapod_gym.app.pareto_run import run_pareto

    argv = ["--budget", "6", "--population", "4", "--scenario", "flat", "--cycles", "1", "--objective", "energy",
            "--objective", "rotation", "--optimum", "x.json", "--quiet", "--no-figures"]
    args = build_parser().parse_args(["pareto", *argv])
    assert ParetoConfig.from_args(args) == ParetoConfig(budget=6, population=4, scenarios=("flat",),
                                                        measured_cycles=1, objectives=("energy", "rotation"),
                                                        optimum="x.json", quiet=True, figures=False)
    with pytest.raises(ValueError, match="run_pareto takes a ParetoConfig, got Namespace"):
        run_pareto(args)
    with pytest.raises(ValueError, match="ParetoConfig.objectives must be a sequence of objective names"):
        ParetoConfig(objectives="energy")


def test_a_pareto_start_that_fails_leaves_no_run_directory(tmp_path, capsys):
    """The shared run-directory flow: a start whose optimiser fails before its first evaluation removes the
    directory it made (here two-step's budget, too small for its phases)."""
    out = tmp_path / "run"
    code = main(["pareto", "--optimizer", "two-step", "--budget", "3", "--population", "2", "--scenario", "flat",
                 "--cycles", "1", "--executor", "serial", "--quiet", "--no-figures", "--out", str(out)])
    assert code == 2 and "budget 3 is too small" in capsys.readouterr().err
    assert not out.exists()
