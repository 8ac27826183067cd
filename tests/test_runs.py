"""``hexapod-gym optimize``'s run directory: printed first, nothing left by a failed start, resume rules."""

import json

import pytest

from hexapod_gym.app.cli import main

TINY = ["--optimizer", "pso", "--budget", "4", "--population", "2", "--scenario", "flat", "--cycles", "1",
        "--executor", "serial", "--no-figures"]


def test_run_directory_first_then_what_follows_the_bar_and_every_session_in_the_wall_time(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["optimize", *TINY, "--out", str(run)]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"run directory: {run}  (continue an interrupted run with --resume {run})")
    assert "evaluating the initial and the best structure on 1 scenario(s)" in err
    import pandas as pd

    # the run's clock when its last evaluation completed (the store's record of the earlier session)
    first = pd.read_csv(run / "history.csv")["wall_time_s"].max()
    # a resumed session (here: of a complete run, with the executor given again) adds to the earlier ones
    assert main(["optimize", "--resume", str(run), "--executor", "serial", "--workers", "1", "--quiet",
                 "--no-figures"]) == 0
    again = json.loads((run / "summary.json").read_text())
    assert again["wall_time_s"] >= first and again["executor"] == "serial"


def test_resume_may_change_the_executor_and_records_it(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["optimize", *TINY, "--out", str(run), "--quiet"]) == 0
    cfg = json.loads((run / "config.json").read_text())
    cfg["executor"] = "dask://127.0.0.1:1"  # the scheduler the run was started on is gone
    (run / "config.json").write_text(json.dumps(cfg))
    assert main(["optimize", "--resume", str(run), "--executor", "serial", "--quiet", "--no-figures"]) == 0
    cfg = json.loads((run / "config.json").read_text())
    assert cfg["executor"] == "serial" and cfg["workers"] == 1
    assert main(["optimize", "--resume", str(run), "--seed", "3"]) == 2
    assert "only --executor and --workers may" in capsys.readouterr().err


@pytest.mark.parametrize("extra,message", [
    (["--budget", "3", "--optimizer", "two-step"], "two-step: budget 3 is too small"),
    (["--scenario", "slope_deg=30,friction=0.05"], "the initial structure does not complete scenario"),
])
def test_a_start_that_fails_leaves_no_run_directory(extra, message, tmp_path, capsys):
    run = tmp_path / "run"
    argv = ["optimize", "--cycles", "1", "--executor", "serial", "--no-figures", "--quiet", "--out", str(run), *extra]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1
    assert not run.exists()


def test_resume_without_a_store_is_refused_not_restarted(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"optimizer": "pso", "options": {}, "budget": 4, "seed": 0,
                                                 "workers": 1, "executor": "serial", "scenarios": ["flat"],
                                                 "measured_cycles": 1}))
    assert main(["optimize", "--resume", str(run), "--quiet", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert f"{run / 'store.sqlite'} is missing" in err and err.count("\n") == 1
    assert sorted(p.name for p in run.iterdir()) == ["config.json"]


def test_the_store_s_resume_true_is_said_as_the_cli_flag(tmp_path, capsys, monkeypatch):
    import hexapod_gym.app.runs as runs

    def taken(*args, **kwargs):  # another process created the store between the check and the start
        raise FileExistsError("run store x already exists; pass resume=True to continue that run")

    monkeypatch.setattr(runs, "minimize", taken)
    run = tmp_path / "run"
    assert main(["optimize", *TINY, "--out", str(run)]) == 2
    err = capsys.readouterr().err
    assert f"continue it with --resume {run}" in err and "resume=True" not in err
