import json
import subprocess
import sys

import pytest

from hexapod_gym.app.cli import main
from hexapod_gym.constants import DEFAULT_CONSTANTS

#: The render's episode: the settle, the warm-up cycle and one measured cycle [s].
_ONE_CYCLE_EPISODE_S = round(DEFAULT_CONSTANTS.simulation.settle_s
                             + (DEFAULT_CONSTANTS.simulation.warmup_cycles + 1)
                             * DEFAULT_CONSTANTS.simulation.cycle_period_s, 2)

COMMANDS = ["optimize", "evaluate", "validate", "render", "scenarios"]


@pytest.mark.parametrize("cmd", COMMANDS)
def test_every_subcommand_has_help(cmd, capsys):
    with pytest.raises(SystemExit) as exc:
        main([cmd, "--help"])
    assert exc.value.code == 0
    assert "usage: hexapod-gym " + cmd in capsys.readouterr().out


def test_console_script_and_module_entry_points():
    out = subprocess.run([sys.executable, "-m", "hexapod_gym", "scenarios"], capture_output=True, text=True)
    assert out.returncode == 0 and "Szabadka3-Uphill30-v0" in out.stdout
    out = subprocess.run(["hexapod-gym", "--help"], capture_output=True, text=True)
    assert out.returncode == 0 and "optimize" in out.stdout


def test_scenarios_lists_every_id(capsys):
    from hexapod_gym.envs import ENV_IDS

    assert main(["scenarios"]) == 0
    out = capsys.readouterr().out
    for eid in ENV_IDS:
        assert eid in out


def test_evaluate_prints_a_table_and_json(capsys):
    assert main(["evaluate", "--initial", "--scenario", "flat", "--cycles", "1"]) == 0
    out = capsys.readouterr().out
    assert "energy" in out and "multi-scenario fitness: 3" in out
    assert main(["evaluate", "--paper-optimum", "--set", "body_height=0.1", "--scenario", "downhill15",
                 "--cycles", "1", "--json"]) == 0
    data = json.loads(capsys.readouterr().out)
    assert data["morphology"]["body_height"] == 0.1
    assert data["scenarios"][0]["scenario"] == "downhill15"


def test_evaluate_reads_json_and_yaml_files(tmp_path, capsys):
    (tmp_path / "m.json").write_text(json.dumps({"body_height": 0.11}))
    (tmp_path / "m.yaml").write_text("body_height: 0.11\nfoot_damping: 200\n")
    (tmp_path / "summary.json").write_text(
        json.dumps({"best_parameters": {"body_height": {"value": 0.11, "unit": "m"}}}))
    for f in ("m.json", "m.yaml", "summary.json"):
        assert main(["evaluate", "--file", str(tmp_path / f), "--scenario", "flat", "--cycles", "1", "--json"]) == 0
        assert json.loads(capsys.readouterr().out)["morphology"]["body_height"] == 0.11


@pytest.mark.parametrize("argv,message", [
    (["evaluate", "--set", "femur=0.1"], "unknown morphology parameter(s) 'femur'"),
    (["evaluate", "--set", "body_height=abc"], "'abc' is not a number"),
    (["evaluate", "--set", "outer_tibia_length=-0.1"], "not physically valid"),
    (["evaluate", "--set", "body_height=nan"], "is not finite"),
    (["evaluate", "--file", "/no/such/file.json"], "does not exist"),
    (["evaluate", "--scenario", "moon"], "unknown scenario name 'moon'"),
    (["evaluate", "--initial", "--paper-optimum"], "choose one of"),
    (["render", "--out", "x.bmp"], "--out must end in"),
    (["validate", "--paper-optimum", "nosuchcolumn"], "unknown Table 7 column"),
    (["validate", "--workers", "0"], "argument --workers: must be an integer in [1, inf], got '0'"),
    (["evaluate", "--scenario", "slope_deg=abc"], "slope_deg must be a finite decimal number, got 'abc'"),
    (["evaluate", "--scenario", "slope=10"], "unknown key 'slope'; valid keys are slope_deg"),
    (["evaluate", "--scenario", "slope_deg=10,gait=gallop"], "scenario gait 'gallop' is unknown"),
    (["render", "--out", "x.mp4", "--fps", "30"], "fps must divide the 100 Hz control rate"),
    (["render", "--out", "x.mp4", "--seconds", "-1"], "seconds must be a positive number, got -1.0"),
    (["render", "--out", "x.png", "--at", "99"],
     f"at_s = 99 s is past the end of the episode; valid: up to {_ONE_CYCLE_EPISODE_S:g} s"),
])
def test_user_errors_are_one_line_with_nonzero_exit(argv, message, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and err.count("\n") == 1 and "Traceback" not in err


def test_malformed_file(tmp_path, capsys):
    bad = tmp_path / "bad.yaml"
    bad.write_text("body_height: [unclosed\n")
    assert main(["evaluate", "--file", str(bad)]) == 2
    assert "is not valid YAML" in capsys.readouterr().err
    (tmp_path / "list.json").write_text("[1, 2]")
    assert main(["evaluate", "--file", str(tmp_path / "list.json")]) == 2
    assert "must hold a mapping" in capsys.readouterr().err
    (tmp_path / "binary.json").write_bytes(bytes(range(128, 256)))
    assert main(["evaluate", "--file", str(tmp_path / "binary.json")]) == 2
    assert "binary.json' is not a text file" in capsys.readouterr().err


def test_render_writes_a_picture_and_a_video(tmp_path):
    import imageio.v3 as iio

    png, gif = tmp_path / "robot.png", tmp_path / "walk.gif"
    assert main(["render", "--out", str(png), "--width", "160", "--height", "120"]) == 0
    assert main(["render", "--paper-optimum", "--scenario", "uphill30", "--out", str(gif), "--seconds", "0.5",
                 "--width", "96", "--height", "64", "--fps", "20"]) == 0
    img = iio.imread(png)
    assert img.shape == (120, 160, 3) and img.std() > 5
    frames = iio.imread(gif, index=None)
    assert frames.shape[0] >= 10


def test_no_traceback_from_the_installed_script():
    out = subprocess.run(["hexapod-gym", "evaluate", "--set", "nope=1"], capture_output=True, text=True)
    assert out.returncode == 2 and "Traceback" not in out.stderr and "nope" in out.stderr


@pytest.mark.slow  # 108 simulations
def test_validate_runs_the_54_scenarios_and_writes_tables(tmp_path, capsys):
    import pandas as pd

    assert main(["validate", "--paper-optimum", "--cycles", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "rotation" in out and "fitted" in out
    table = pd.read_csv(tmp_path / "validation_scenarios.csv")
    assert len(table) == 108 and set(table.structure) == {"original", "candidate"}
    tests = pd.read_csv(tmp_path / "validation_tests.csv")
    assert set(tests.objective) >= {"energy", "torque", "rotation"} and tests.p.between(0, 1).all()


TINY = ["--budget", "12", "--population", "3", "--scenario", "flat", "--cycles", "1", "--quiet"]


@pytest.fixture(scope="module")
def tiny_run(tmp_path_factory):
    """The default main job (two-step, batched on two threads) on TINY: its run directory and its stdout."""
    import contextlib
    import io

    run, out = tmp_path_factory.mktemp("tiny") / "run", io.StringIO()
    with contextlib.redirect_stdout(out):
        assert main(["optimize", *TINY, "--workers", "2", "--out", str(run)]) == 0
    return run, out.getvalue()


def test_optimize_writes_the_run_directory(tiny_run, capsys):
    import pandas as pd

    run, stdout = tiny_run
    assert "best multi-scenario fitness" in stdout
    for name in ("config.json", "store.sqlite", "history.csv", "history.parquet", "summary.json", "convergence.png",
                 "objectives.png", "parameters.png", "robot.png"):
        assert (run / name).exists(), name
    summary = json.loads((run / "summary.json").read_text())
    assert summary["n_evaluations"] == 12 and summary["optimizer"] == "two-step" and summary["seed"] == 0
    assert summary["best_parameters"]["body_height"]["unit"] == "m"
    assert set(summary["optimizer_report"]["groups"]) == {"step1", "step2", "carry_over"}
    hist = pd.read_parquet(run / "history.parquet")
    assert len(hist) == 12 and {"phase", "fitness", "flat.energy", "body_height"} <= set(hist.columns)
    assert summary["best_fitness"] == hist.fitness.min()  # the summary reports the history's best
    assert len(pd.read_csv(run / "history.csv")) == 12
    # an existing run is not overwritten
    assert main(["optimize", *TINY, "--out", str(run)]) == 2
    assert "already holds a run" in capsys.readouterr().err


def test_optimize_resume_finishes_a_killed_two_step_run_as_an_uninterrupted_one(tmp_path, tiny_run):
    """The main job's default optimiser (two-step) SIGKILLed inside step 1 (6 of 12 evaluations stored: pilot 4,
    step 1 4, step 2 4): ``optimize --resume`` completes it, evaluating only the missing 6, and its history is
    the uninterrupted run's (``tiny_run``, batched on two threads: the history does not depend on the executor)."""
    import signal
    import sqlite3
    from pathlib import Path

    import pandas as pd

    from optimizers import TIMING_COLUMNS

    from stop_points import child_code, wait_for_stop

    run, reference = tmp_path / "killed", tiny_run[0]
    args = ["optimize", *TINY, "--executor", "serial", "--no-figures"]
    code = child_code(6, str(Path(__file__).resolve().parent),
                      f"import runpy; sys.argv = ['hexapod-gym', *{args!r}, '--out', {str(run)!r}]\n"
                      "runpy.run_module('hexapod_gym', run_name='__main__')\n")
    proc = subprocess.Popen([sys.executable, "-c", code], stdout=subprocess.PIPE, stderr=subprocess.PIPE)
    wait_for_stop(proc)
    proc.send_signal(signal.SIGKILL)
    proc.communicate(timeout=60)
    with sqlite3.connect(run / "store.sqlite") as con:
        assert con.execute("select count(*) from evaluations").fetchone()[0] == 6
    out = subprocess.run(["hexapod-gym", "optimize", "--resume", str(run), "--quiet", "--no-figures"],
                         capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    summary = json.loads((run / "summary.json").read_text())
    assert summary["n_evaluations"] == 12 and summary["optimizer"] == "two-step"
    resumed, uninterrupted = (pd.read_csv(d / "history.csv").drop(columns=list(TIMING_COLUMNS))
                              for d in (run, reference))
    pd.testing.assert_frame_equal(resumed, uninterrupted)
    assert resumed.phase.tolist() == ["pilot"] * 4 + ["step1"] * 4 + ["step2"] * 4


@pytest.mark.parametrize("argv,message", [
    (["optimize", "--optimizer", "simplex"], "unknown optimiser 'simplex'"),
    (["optimize", "--budget", "0"], "argument --budget: must be an integer in [1, inf], got '0'"),
    (["optimize", "--workers", "0"], "argument --workers: must be an integer in [1, inf], got '0'"),
    (["optimize", "--resume", "/no/such/run"], "is not a run directory"),
    (["optimize", "--scenario", "mars"], "unknown scenario name 'mars'"),
    (["optimize", "--executor", "threads"], "executor must be None, 'serial', 'processes'"),
    (["optimize", "--executor", "dask://scheduler"], "expected dask://HOST:PORT"),
    (["optimize", "--executor", "serial", "--workers", "2"], "n_workers must be 1"),
    (["optimize", "--optimizer", "pso", "--inner", "ga"], "--inner is two-step's inner optimiser"),
    (["optimize", "--resume", "runs/x", "--seed", "10"], "--seed cannot be given with it"),
])
def test_optimize_errors(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and "Traceback" not in err
    assert not (tmp_path / "runs").exists() or not any((tmp_path / "runs").iterdir())


def test_optimize_paper_budget_per_optimizer():
    from hexapod_gym.app.cli import build_parser
    from hexapod_gym.app.runs import RunConfig, resolve_config

    parse = lambda *a: resolve_config(RunConfig.from_args(build_parser().parse_args(["optimize", *a])))  # noqa: E731
    two = parse("--paper")
    assert two["budget"] == 3 * 80 * 30 and two["options"]["inner_options"] == {"popsize": 80}
    pso = parse("--paper", "--optimizer", "pso")
    assert pso["budget"] == 80 * 30 and pso["options"] == {"popsize": 80}
    assert parse("--optimizer", "cmaes")["options"] == {}  # cma's own population unless --population
    assert parse("--optimizer", "cmaes", "--population", "12")["options"] == {"popsize": 12}
    assert parse("--executor", "serial")["workers"] == 1 and parse()["workers"] == 2


def test_optimize_resume_of_a_corrupt_store_is_a_one_line_error(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "config.json").write_text(json.dumps({"optimizer": "pso", "options": {}, "budget": 4, "seed": 0,
                                                 "workers": 1, "executor": "serial", "scenarios": ["flat"],
                                                 "measured_cycles": 1, "paper": False}))
    (run / "store.sqlite").write_bytes(b"this is not a database" * 100)
    assert main(["optimize", "--resume", str(run), "--quiet", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert "is not a readable run store" in err and "Traceback" not in err and err.count("\n") == 1


def test_a_warning_is_one_line_on_stderr_and_shown_once(tmp_path, capsys):
    """A budget too short for two-step's phases: each phase's warning once, as one line without a source line."""
    argv = ["optimize", "--budget", "6", "--population", "2", "--scenario", "flat", "--cycles", "1", "--quiet",
            "--no-figures", "--out", str(tmp_path / "run")]
    assert main(argv) == 0
    err = capsys.readouterr().err.splitlines()
    warned = [line for line in err if line.startswith("hexapod-gym: warning: ")]
    assert warned and all(line.startswith("hexapod-gym: warning: two-step: phase ") for line in warned), err
    assert all(line in warned or line.startswith("run directory: ") for line in err), err
    assert len(warned) == len(set(warned)) == len({line.split("'")[1] for line in warned})  # each phase once
    assert not any("UserWarning" in line or "opt = make(" in line for line in err)


def test_a_user_error_is_one_line_and_a_bug_keeps_its_traceback(monkeypatch, capsys):
    import numpy as np
    import pandas as pd

    import hexapod_gym.app.cli as cli
    from hexapod_gym.morphology import Morphology

    def refused(args):  # the package's own refusal of a bad value
        Morphology(body_height=-1.0)

    monkeypatch.setattr(cli, "cmd_evaluate", refused)
    assert main(["evaluate"]) == 2
    err = capsys.readouterr().err
    assert err.startswith("hexapod-gym evaluate: error: morphology parameter 'body_height'") and err.count("\n") == 1
    for bug in (lambda args: np.zeros(3) + np.zeros(2), lambda args: pd.DataFrame({"a": [1]}).astype({"a": "x"}),
                lambda args: [][0]):
        monkeypatch.setattr(cli, "cmd_evaluate", bug)
        with pytest.raises((ValueError, TypeError, IndexError)):
            main(["evaluate"])
