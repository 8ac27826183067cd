import json
import subprocess
import sys

import pytest

from hexapod_gym.cli import main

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
    (tmp_path / "summary.json").write_text(json.dumps({"best_parameters": {"body_height": {"value": 0.11, "unit": "m"}}}))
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


def test_validate_runs_the_54_scenarios_and_writes_tables(tmp_path, capsys):
    import pandas as pd

    assert main(["validate", "--paper-optimum", "--cycles", "1", "--out", str(tmp_path)]) == 0
    out = capsys.readouterr().out
    assert "rotation" in out and "fitted" in out
    table = pd.read_csv(tmp_path / "validation_scenarios.csv")
    assert len(table) == 108 and set(table.structure) == {"original", "candidate"}
    tests = pd.read_csv(tmp_path / "validation_tests.csv")
    assert set(tests.objective) >= {"energy", "torque", "rotation"} and tests.p.between(0, 1).all()
