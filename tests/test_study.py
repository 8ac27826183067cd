"""Design study files: the schema and its checks, ``study init``'s round trip, and ``--study`` through the
commands (run directory copy, summary, resume, the default study reproducing the default run)."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pandas as pd
import pytest

from hexapod_gym.app.cli import main
from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import PARAMETER_NAMES, PARAMETERS, Morphology
from hexapod_gym.scenarios import PAPER_SET
from hexapod_gym.study import load_study, parse_study, study_init_text

TIMING = ["wall_time_s", "eval_time_s"]


def _write(tmp_path, text: str, name: str = "study.yaml") -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def _history(run_dir: Path) -> pd.DataFrame:
    return pd.read_csv(run_dir / "history.csv").drop(columns=TIMING)


# ---------------------------------------------------------------------------------------------- study init
def test_study_init_loads_back_to_exactly_the_defaults(tmp_path):
    study = load_study(_write(tmp_path, study_init_text()))
    assert study.constants == DEFAULT_CONSTANTS
    assert study.settings == EvaluationSettings()
    assert study.scenarios == PAPER_SET
    assert study.free == PARAMETER_NAMES
    assert study.bounds_map == {p.name: (p.lower, p.upper) for p in PARAMETERS}
    assert study.start == Morphology()
    assert study.differences() == {}


def test_study_init_comments_every_value_with_its_source(capsys):
    assert main(["study", "init"]) == 0
    lines = capsys.readouterr().out.splitlines()
    text = "\n".join(lines)
    # the sources come from the constants' own comments and parameters.csv
    assert "# Terminal resistance R [Ω] (assumed, typical of the series" in text
    assert "resistance_ohm: 4.1 Ω" in text
    assert "# Feet spring constant (spring_damper; paper Table 2" in text
    for i, line in enumerate(lines):  # every value line is preceded by a comment line
        stripped = line.strip()
        if ":" in stripped and not stripped.startswith(("#", "-")) and not stripped.endswith(":") \
                and not stripped.startswith(("name:", "description:")):
            assert lines[i - 1].strip().startswith("#"), f"no source comment above {line!r}"


def test_an_absent_section_or_key_is_the_papers_value():
    study = parse_study({"constants": {"motor": {"gear_ratio": 100}}})
    assert study.constants.motor.gear_ratio == 100.0
    assert study.constants.motor.resistance_ohm == DEFAULT_CONSTANTS.motor.resistance_ohm
    assert study.settings.constants is study.constants
    assert study.differences() == {"constants.motor.gear_ratio": {"value": 100.0, "default": 134.0}}


def test_values_with_units_are_converted_to_si():
    study = parse_study({
        "constants": {"battery": {"stored_energy_j": "74 Wh"}, "masses": {"electronics": "1500 g"},
                      "joint_limits": {"swing": ["-50 deg", "50 deg"]}, "friction": {"ground_solref": ["4 ms", 1]}},
        "search": {"body_height": {"start": "95 mm", "lower": {"value": 7, "unit": "cm"}, "upper": "0.12 m"},
                   "foot_damping": {"fixed": "0.2 kN*s/m"}},
        "scenarios": [{"slope_deg": "0.1 rad", "payload_kg": "500 g", "weight": 2}],
    })
    assert study.constants.battery.stored_energy_j == 74 * 3600.0
    assert study.constants.masses.electronics == 1.5
    assert study.constants.joint_limits.swing == pytest.approx((-math.radians(50), math.radians(50)))
    assert study.constants.friction.ground_solref == (0.004, 1.0)
    assert study.start.body_height == 0.095 and study.bounds_map["body_height"] == (0.07, 0.12)
    assert "foot_damping" not in study.free and study.start.foot_damping == 200.0
    (ws,) = study.scenarios
    assert ws.scenario.slope_deg == pytest.approx(math.degrees(0.1)) and ws.scenario.payload_kg == 0.5
    assert ws.weight == 2.0


def test_a_changed_start_normalises_the_fitness_and_a_changed_ground_moves_the_scenarios():
    study = parse_study({"search": {"body_height": {"start": 0.11}},
                         "constants": {"friction": {"foot_ground": 1.5}}})
    assert study.settings.reference_design == Morphology(body_height=0.11)
    assert [ws.scenario.friction for ws in study.scenarios] == [1.5, 1.5, 1.5]
    assert parse_study({}).settings.reference_design is None  # the initial structure: the default settings


# ---------------------------------------------------------------------------------------------- bad files
BAD_STUDIES = [
    ("unknown key", "constants:\n  motor:\n    gear_ration: 100\n", "constants.motor.gear_ration: unknown key"),
    ("unknown section", "robot: {}\n", "robot: unknown key"),
    ("unknown search key", "search:\n  body_height: {begin: 0.1}\n", "search.body_height.begin: unknown key"),
    ("duplicate key", "constants:\n  motor:\n    gear_ratio: 100\n    gear_ratio: 120\n", "duplicate key 'gear_ratio'"),
    ("duplicate section", "search: {}\nsearch: {}\n", "duplicate key 'search'"),
    ("wrong unit", "search:\n  body_height: {start: 95 kg}\n", "search.body_height.start: 'kg' is not a unit"),
    ("unknown unit", "constants:\n  motor:\n    resistance_ohm: 4 furlong\n",
     "constants.motor.resistance_ohm: 'furlong' is not a known unit"),
    ("unit on a ratio", "constants:\n  motor:\n    gear_ratio: 100 mm\n", "constants.motor.gear_ratio: 'mm'"),
    ("out of range (morphology)", "search:\n  body_height: {start: 0.01 m}\n", "search.body_height"),
    ("out of range (limits)", "search:\n  body_height: {lower: 0.2, upper: 0.1}\n", "search.body_height"),
    ("out of range (constants)", "constants:\n  simulation:\n    measured_cycles: 0\n", "constants.simulation"),
    ("out of range (motor)", "constants:\n  motor:\n    resistance_ohm: -4 ohm\n",
     "MotorConstants.resistance_ohm = -4.0 must be a finite number > 0"),
    ("unknown choice", "constants:\n  simulation:\n    integrator: leapfrog\n", "SimulationConstants.integrator"),
    ("out of range (scenario)", "scenarios:\n  - {slope_deg: 60, weight: 1}\n", "scenarios[0]"),
    ("out of range (evaluation)", "evaluation:\n  measured_cycles: 1000\n", "evaluation"),
    ("all weights zero", "evaluation:\n  weights: {energy: 0}\n",
     "evaluation: weights must give at least one objective a weight > 0"),
    ("all scenario weights zero", "scenarios:\n  - {name: flat, weight: 0}\n", "scenarios"),
    ("wrong type (string)", "constants:\n  walking:\n    swing_profile: 3\n", "constants.walking.swing_profile"),
    ("wrong type (integer)", "constants:\n  simulation:\n    warmup_cycles: 1.5\n",
     "constants.simulation.warmup_cycles"),
    ("wrong type (number)", "constants:\n  motor:\n    gear_ratio: [1, 2]\n", "constants.motor.gear_ratio"),
    ("wrong type (bool)", "constants:\n  motor:\n    gear_ratio: true\n", "constants.motor.gear_ratio"),
    ("wrong type (section)", "constants: [1, 2]\n", "constants: must be a mapping"),
    ("fixed and free", "search:\n  body_height: {fixed: 0.1, lower: 0.08}\n", "search.body_height: give either"),
    ("nothing free", "search:\n" + "".join(f"  {n}: {{fixed: {p.initial}}}\n" for n, p in
                                           zip(PARAMETER_NAMES, PARAMETERS)), "search: every parameter is fixed"),
    ("unknown scenario", "scenarios:\n  - {name: moon}\n", "scenarios"),
    ("empty file", "", "the file is empty"),
    ("not a mapping", "- 1\n- 2\n", "a study is a mapping"),
    ("malformed", "constants: {motor: [\n", "not valid YAML"),
]


@pytest.mark.parametrize("text, expected", [case[1:] for case in BAD_STUDIES], ids=[c[0] for c in BAD_STUDIES])
def test_a_bad_study_file_is_a_one_line_error_exit_2_and_writes_nothing(tmp_path, capsys, text, expected):
    study = _write(tmp_path, text)
    out = tmp_path / "run"
    before = sorted(tmp_path.iterdir())
    assert main(["optimize", "--study", str(study), "--out", str(out), "--budget", "2", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err, err
    assert str(study) in err  # the file is named, and the key
    assert not out.exists() and sorted(tmp_path.iterdir()) == before


@pytest.mark.parametrize("command", [["evaluate"], ["validate", "--quick"], ["render", "--out", "x.png"],
                                     ["export", "--out", "exported"], ["pareto", "--out", "run"],
                                     ["study", "check"]])
def test_every_command_refuses_a_bad_study_file_the_same_way(tmp_path, capsys, monkeypatch, command):
    monkeypatch.chdir(tmp_path)
    study = _write(tmp_path, "constants:\n  motor:\n    gear_ration: 100\n")
    argv = [*command, str(study)] if command[0] == "study" else [command[0], "--study", str(study), *command[1:]]
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "constants.motor.gear_ration: unknown key" in err
    assert sorted(p.name for p in tmp_path.iterdir()) == ["study.yaml"]


def test_scenario_with_study_is_refused_for_a_run(tmp_path, capsys):
    study = _write(tmp_path, study_init_text())
    assert main(["optimize", "--study", str(study), "--scenario", "flat", "--out", str(tmp_path / "r")]) == 2
    assert "--scenario cannot be given with --study" in capsys.readouterr().err
    assert not (tmp_path / "r").exists()


# ---------------------------------------------------------------------------------------------- through the runs
QUICK = ["--budget", "8", "--cycles", "1", "--quiet", "--no-figures"]


@pytest.fixture(scope="module")
def default_runs(tmp_path_factory):
    """The default main job at a small budget, with the paper's study file and without one."""
    root = tmp_path_factory.mktemp("study-runs")
    study = root / "s.yaml"
    study.write_text(study_init_text(), encoding="utf-8")
    assert main(["optimize", "--out", str(root / "plain"), *QUICK]) == 0
    assert main(["optimize", "--study", str(study), "--out", str(root / "study"), *QUICK]) == 0
    return root


def test_the_papers_study_file_reproduces_the_default_main_job_bit_for_bit(default_runs):
    plain, study = _history(default_runs / "plain"), _history(default_runs / "study")
    assert len(plain) == 8 and "phase" in plain.columns  # the default optimiser: two-step
    pd.testing.assert_frame_equal(plain, study, check_exact=True)


def test_the_run_directory_keeps_the_study_and_records_it(default_runs):
    run = default_runs / "study"
    assert (run / "study.yaml").read_text(encoding="utf-8") == study_init_text()
    config = json.loads((run / "config.json").read_text())
    summary = json.loads((run / "summary.json").read_text())
    assert config["study"]["source"] == str(default_runs / "s.yaml")
    assert config["study"]["differs"] == {} and summary["study"] == config["study"]
    assert len(config["study"]["sha256"]) == 64
    assert "study" not in json.loads((default_runs / "plain" / "config.json").read_text())


def test_changing_one_constant_changes_the_result_and_the_run_says_which(default_runs, tmp_path):
    text = study_init_text().replace("gear_ratio: 134.0", "gear_ratio: 100.0")
    assert text != study_init_text()
    study = _write(tmp_path, text)
    assert main(["optimize", "--study", str(study), "--out", str(tmp_path / "geared"), *QUICK]) == 0
    changed, plain = _history(tmp_path / "geared"), _history(default_runs / "plain")
    assert not changed["fitness"].equals(plain["fitness"])
    summary = json.loads((tmp_path / "geared" / "summary.json").read_text())
    assert summary["study"]["differs"] == {"constants.motor.gear_ratio": {"value": 100.0, "default": 134.0}}
    assert summary["study"]["source"] == str(study)


def test_resume_refuses_a_run_whose_study_file_changed(default_runs, capsys):
    run = default_runs / "study"
    copy = run / "study.yaml"
    original = copy.read_bytes()
    config = (run / "config.json").read_bytes()
    try:
        copy.write_bytes(original.replace(b"gear_ratio: 134.0", b"gear_ratio: 120.0"))
        assert main(["optimize", "--resume", str(run), "--quiet", "--no-figures"]) == 2
        err = capsys.readouterr().err
        assert err.count("\n") == 1 and "study.yaml has changed since the run started" in err
        assert (run / "config.json").read_bytes() == config
    finally:
        copy.write_bytes(original)


def test_resume_refuses_another_study_file(default_runs, tmp_path, capsys):
    other = _write(tmp_path, study_init_text().replace("gear_ratio: 134.0", "gear_ratio: 120.0"))
    assert main(["optimize", "--resume", str(default_runs / "study"), "--study", str(other), "--quiet"]) == 2
    assert "is not the study file" in capsys.readouterr().err


def test_budget_extension_is_refused_for_two_step_with_the_reason(default_runs, capsys):
    run = default_runs / "plain"
    config = (run / "config.json").read_bytes()
    assert main(["optimize", "--resume", str(run), "--budget", "16", "--quiet", "--no-figures"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "splits the budget between its pilot" in err
    assert (run / "config.json").read_bytes() == config


def test_export_with_a_study_records_it(tmp_path):
    study = _write(tmp_path, "constants:\n  geometry:\n    foot_radius: 18 mm\n")
    out = tmp_path / "exported"
    assert main(["export", "--study", str(study), "--out", str(out), "--no-picture"]) == 0
    record = json.loads((out / "study.json").read_text(encoding="utf-8"))
    assert record["differs"] == {"constants.geometry.foot_radius": {"value": 0.018, "default": 0.015}}
    assert (out / "study.yaml").read_bytes() == study.read_bytes()
    # the model is built with the study's constants
    assert '<geom name="L1_foot" size="0.018 0 0"' in (out / "robot.xml").read_text()


def test_resume_with_a_larger_budget_extends_a_finished_run_as_the_longer_run(tmp_path):
    small = ["--optimizer", "pso", "--population", "2", "--cycles", "1", "--quiet", "--no-figures"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["optimize", "--budget", "2", "--out", str(a), *small]) == 0
    first = _history(a)
    assert main(["optimize", "--resume", str(a), "--budget", "4", "--quiet", "--no-figures"]) == 0
    assert main(["optimize", "--budget", "4", "--out", str(b), *small]) == 0
    extended = _history(a)
    pd.testing.assert_frame_equal(extended.iloc[:2], first, check_exact=True)
    pd.testing.assert_frame_equal(extended, _history(b), check_exact=True)
    assert json.loads((a / "config.json").read_text())["budget"] == 4
    assert json.loads((a / "summary.json").read_text())["n_evaluations"] == 4


# ---------------------------------------------------------------------------------------------- the documentation
DOC = (Path(__file__).resolve().parents[1] / "docs" / "study.md").read_text(encoding="utf-8")


def _blocks(language: str) -> list[str]:
    import re

    return re.findall(rf"```{language}\n(.*?)```", DOC, flags=re.S)


def test_the_documented_study_files_load_and_the_documented_typo_fails_as_documented(tmp_path):
    blocks = _blocks("yaml")
    assert len(blocks) >= 3
    for i, block in enumerate(blocks):
        path = _write(tmp_path, block, f"block{i}.yaml")
        if "gear_ration" in block:
            with pytest.raises(ValueError, match="constants.motor.gear_ration: unknown key; valid: torque_constant"):
                load_study(path)
        else:
            load_study(path)
    assert "constants.motor.gear_ration: unknown key" in DOC


def test_the_documented_commands_are_valid_command_lines():
    import shlex

    from hexapod_gym.app.cli import build_parser

    commands = [line for block in _blocks("sh") for line in block.splitlines() if line.startswith("hexapod-gym ")]
    assert len(commands) >= 8
    for command in commands:
        argv = shlex.split(command.split(">")[0])[1:]
        build_parser().parse_args(argv)  # exits (a SystemExit) on a bad option


def test_the_example_studies_load_and_differ_from_the_paper_as_they_say():
    root = Path(__file__).resolve().parents[1] / "examples" / "studies"
    light = load_study(root / "light_battery_low_gear.yaml")
    assert set(light.differences()) == {"constants.battery.stored_energy_j", "constants.masses.electronics",
                                        "constants.motor.gear_ratio"}
    assert light.constants.battery.stored_energy_j == pytest.approx(159840.0)
    long = load_study(root / "long_body_stiff_drives.yaml")
    assert long.constants.geometry.body_length == 0.48 and long.constants.drive.kp_volt_per_rad == 4.5
    assert "foot_damping" not in long.free and long.start.foot_damping == 319.16
    assert [ws.name for ws in long.scenarios] == ["flat", "uphill30", "downhill30", "flat-payload1kg"]


def test_a_studys_problem_is_normalised_by_its_own_start_under_its_own_constants():
    from hexapod_gym.app.study import study_problem
    from hexapod_gym.fitness import reference_objectives

    study = parse_study({"constants": {"motor": {"gear_ratio": 100}}, "search": {"body_height": {"start": 0.11}},
                         "scenarios": [{"name": "flat", "weight": 2}]})
    problem = study_problem(study, measured_cycles=1)
    assert problem.morphology(problem.space.x0) == study.start
    assert problem.evaluate(problem.space.x0).fitness == 6.0  # 2 × (1 + 0 + 1 + 1): the start against itself
    flat = study.scenarios[0].scenario
    paper = EvaluationSettings(measured_cycles=1)
    assert reference_objectives(flat, problem.settings) != reference_objectives(flat, paper)
    # the cache key covers the constants: the same start under the paper's constants is another reference
    same_start = EvaluationSettings(measured_cycles=1, reference_design=study.start)
    assert reference_objectives(flat, same_start) != reference_objectives(flat, problem.settings)


def test_study_check_lists_what_differs_and_refuses_a_bad_file(tmp_path, capsys):
    good = _write(tmp_path, "search:\n  body_height: {upper: 110 mm}\n  foot_damping: {fixed: 300}\n", "good.yaml")
    assert main(["study", "check", str(good)]) == 0
    out = capsys.readouterr().out
    assert "study 'good'" in out and "18 free parameters" in out and "2 value(s) differ" in out
    assert "search.body_height.upper: 0.11 (paper: 0.12)" in out
    assert "search.foot_damping: {'fixed': 300.0} (paper: {'start': 100.0, 'lower': 50.0, 'upper': 500.0})" in out
    assert main(["study", "check", str(tmp_path / "missing.yaml")]) == 2
    assert "does not exist" in capsys.readouterr().err


def test_pareto_resume_with_a_larger_budget_extends_the_run_as_the_longer_run(tmp_path):
    small = ["--population", "4", "--scenario", "flat", "--cycles", "1", "--executor", "serial", "--quiet",
             "--no-figures"]
    a, b = tmp_path / "a", tmp_path / "b"
    assert main(["pareto", "--budget", "4", "--out", str(a), *small]) == 0
    first = _history(a)
    assert main(["pareto", "--resume", str(a), "--budget", "8", "--quiet", "--no-figures"]) == 0
    assert main(["pareto", "--budget", "8", "--out", str(b), *small]) == 0
    pd.testing.assert_frame_equal(_history(a).iloc[:4], first, check_exact=True)
    pd.testing.assert_frame_equal(_history(a), _history(b), check_exact=True)
    assert pd.read_csv(a / "front.csv").equals(pd.read_csv(b / "front.csv"))
