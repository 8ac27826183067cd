"""Bad input through the API and the CLI: refused in one line naming the argument, never coerced silently."""

import json

import numpy as np
import pytest

from hexapod_gym import EvaluationSettings, Morphology, Scenario, evaluate
from hexapod_gym.app.cli import main
from hexapod_gym.fitness import MAX_MEASURED_CYCLES
from hexapod_gym.scenarios import as_weighted_scenarios


def _one_line_error(argv, capsys):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "Traceback" not in err, err
    return err


@pytest.mark.parametrize("vector", [["0.1"] * 19, [True] * 19, np.array(["0.1"] * 19), ["0.1"] + [0.1] * 18])
def test_vectors_of_strings_or_booleans_are_refused(vector):
    with pytest.raises(ValueError, match="19 real numbers|must be a real number"):
        Morphology.from_vector(vector)
    with pytest.raises(ValueError):
        Morphology.coerce(vector)


def test_an_int_too_large_for_a_float_is_a_one_line_value_error(tmp_path, capsys):
    for make in (lambda: Morphology(body_height=10**400), lambda: Morphology.from_vector([10**400] * 19),
                 lambda: Morphology.from_mapping({"foot_damping": -10**400}), lambda: Scenario(slope_deg=10**400)):
        with pytest.raises(ValueError) as exc:
            make()
        assert "\n" not in str(exc.value) and "float" in str(exc.value)
    f = tmp_path / "huge.json"
    f.write_text('{"body_height": 1' + "0" * 400 + "}")
    assert "'body_height' is an integer of 401 digits" in _one_line_error(["evaluate", "--file", str(f)], capsys)


def test_unknown_keyword_and_wrong_settings_are_value_errors_naming_the_argument():
    with pytest.raises(ValueError, match="unknown morphology parameter.*'bogus'"):
        Morphology(bogus=1)
    with pytest.raises(ValueError, match="settings must be a hexapod_gym.EvaluationSettings, got str 'x'"):
        evaluate(settings="x")
    assert Morphology(body_height=0.1).body_height == 0.1  # keywords and pickling still work
    import pickle

    assert pickle.loads(pickle.dumps(Morphology(body_height=0.1))) == Morphology(body_height=0.1)


@pytest.mark.parametrize("weight", ["2", True, float("nan"), -1.0, 10**400], ids=["str", "bool", "nan", "neg", "huge"])
def test_scenario_weights_must_be_real_numbers(weight):
    with pytest.raises(ValueError, match="scenario weight of 'flat' must be a finite number"):
        as_weighted_scenarios([("flat", weight)])


def test_settings_bound_the_measured_cycles_and_refuse_non_numbers():
    for bad in (MAX_MEASURED_CYCLES + 1, 1.5, True, "3"):
        with pytest.raises(ValueError, match=rf"measured_cycles must be an integer in \[1, {MAX_MEASURED_CYCLES}\]"):
            EvaluationSettings(measured_cycles=bad)
    with pytest.raises(ValueError, match="weight of 'energy' must be a finite number"):
        EvaluationSettings(weights={"energy": "1"})
    assert EvaluationSettings(measured_cycles=MAX_MEASURED_CYCLES).measured_cycles == MAX_MEASURED_CYCLES


@pytest.mark.parametrize("argv,message", [
    (["evaluate", "--set", "body_height=1_0"], "--set body_height: '1_0' is not a number"),
    (["evaluate", "--set", "body_height= 0.1"], "--set body_height: ' 0.1' is not a number"),
    (["evaluate", "--set", "body_height=infinity"], "--set body_height: 'infinity' is not finite"),
    (["evaluate", "--scenario", "slope_deg=1_0"], "slope_deg must be a finite decimal number, got '1_0'"),
    (["evaluate", "--cycles", "1.5"], "argument --cycles: must be an integer in [1, 100], got '1.5'"),
    (["evaluate", "--cycles", "100000"], "argument --cycles: must be an integer in [1, 100], got '100000'"),
    (["optimize", "--cycles", "1_0"], "argument --cycles: must be an integer in [1, 100], got '1_0'"),
    (["optimize", "--seed", "-1"], "argument --seed: must be an integer in [0, 4294967295], got '-1'"),
    (["optimize", "--seed", "1.5"], "argument --seed: must be an integer"),
    (["evaluate", "--paper-optimum", ""], "unknown Table 7 column ''; valid: all_80x30"),
    (["evaluate", "--file", ""], "is a directory"),
])
def test_cli_refuses_what_python_would_coerce(argv, message, capsys, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    assert message in _one_line_error(argv, capsys)
    assert not (tmp_path / "runs").exists()


def test_a_csv_morphology_file_is_refused_by_format(tmp_path, capsys):
    f = tmp_path / "m.csv"
    f.write_text("name,value\nbody_height,0.1\n")
    err = _one_line_error(["evaluate", "--file", str(f)], capsys)
    assert "CSV is not supported; use JSON (.json) or YAML (.yaml, .yml)" in err


def test_a_value_outside_the_search_box_is_noted(capsys):
    assert main(["evaluate", "--set", "body_height=5", "--scenario", "flat", "--cycles", "1"]) == 0
    err = capsys.readouterr().err
    assert "note: body_height = 5 m lies outside the paper's search box [0.07, 0.12] m" in err
    assert main(["evaluate", "--set", "body_height=0.1", "--scenario", "flat", "--cycles", "1"]) == 0
    assert "note:" not in capsys.readouterr().err


def test_version(capsys):
    from hexapod_gym import __version__

    with pytest.raises(SystemExit) as exc:
        main(["--version"])
    assert exc.value.code == 0 and capsys.readouterr().out.strip() == f"hexapod-gym {__version__}"


def test_bool_actions_are_refused():
    import gymnasium as gym

    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1)
    env.reset(seed=0)
    for action in (np.zeros(24, bool), [False] * 24):
        with pytest.raises(ValueError, match="booleans and strings are not converted"):
            env.step(action)
    assert env.unwrapped.simulation.periods_run == 0


def test_help_documents_validate_rows_render_content_and_the_cycles_bound(capsys):
    for cmd, words in (("validate", ["energy_norm_paper", "energy_norm_fitted", "39·slope_deg"]),
                       ("render", ["one warm-up gait cycle", "measured_cycles=1"]),
                       ("optimize", ["1…100", "default 1200", "may be changed on --resume"])):
        with pytest.raises(SystemExit):
            main([cmd, "--help"])
        text = " ".join(capsys.readouterr().out.split())
        for w in words:
            assert w in text, (cmd, w)


def test_config_json_needs_every_key(tmp_path, capsys):
    run = tmp_path / "run"
    run.mkdir()
    (run / "store.sqlite").write_bytes(b"")
    cfg = {"optimizer": "pso", "options": {}, "budget": 4, "seed": 0, "workers": 1, "executor": "serial",
           "scenarios": ["flat"]}
    resume = ["optimize", "--resume", str(run), "--quiet", "--no-figures"]
    (run / "config.json").write_text("{not json")
    assert f"{run / 'config.json'}: not valid JSON" in _one_line_error(resume, capsys)
    (run / "config.json").write_text(json.dumps({k: v for k, v in cfg.items() if k != "workers"}))
    assert f"{run / 'config.json'}: missing key 'workers'" in _one_line_error(resume, capsys)
    (run / "config.json").write_text(json.dumps(dict(cfg, budget="4")))
    assert "'budget' must be a JSON int, got '4'" in _one_line_error(resume, capsys)
