"""The exported MJCF compiles to the library's model exactly and steps identically; the sheet and the CLI."""

from __future__ import annotations

import json

import mujoco
import numpy as np
import pandas as pd
import pytest

from hexapod_gym.app.cli import main
from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.export import export_design, parameter_sheet, to_mjcf
from hexapod_gym.model import build_model, build_spec
from hexapod_gym.morphology import PARAMETERS, Morphology, paper_optimum
from hexapod_gym.scenario import Scenario

#: A design with full-precision values (an optimiser's output), on a slope with a payload: every number in
#: the model has more digits than MjSpec.to_xml's %g writes.
RNG = np.random.default_rng(7)
DESIGN = Morphology(**{p.name: p.lower + RNG.random() * (p.upper - p.lower) for p in PARAMETERS})
SCENARIO = Scenario(slope_deg=-23.7, payload_kg=1.2345678, friction=0.93)

#: The fields the issue names, checked one by one (then every array of MjModel).
FIELDS = ("body_mass", "body_inertia", "body_pos", "body_quat", "body_ipos", "body_iquat", "body_subtreemass",
          "geom_size", "geom_pos", "geom_quat", "geom_friction", "geom_solref", "jnt_range", "jnt_axis",
          "jnt_stiffness", "dof_armature", "dof_damping", "dof_frictionloss", "tendon_armature", "tendon_damping",
          "tendon_frictionloss", "wrap_objid", "wrap_prm", "actuator_gainprm", "actuator_biasprm", "actuator_gear",
          "actuator_dynprm", "actuator_dyntype", "actuator_gaintype", "actuator_biastype", "sensor_type",
          "sensor_objid")


def _library_model(m=DESIGN, sc=SCENARIO) -> mujoco.MjModel:
    return build_model(m, sc, DEFAULT_CONSTANTS).model


def _differing_arrays(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    names = [n for n in dir(a) if not n.startswith("_") and isinstance(getattr(a, n), np.ndarray)]
    return [n for n in names if not np.array_equal(getattr(a, n), getattr(b, n), equal_nan=True)]


@pytest.fixture(scope="module")
def reloaded(tmp_path_factory):
    path = tmp_path_factory.mktemp("mjcf") / "robot.xml"
    path.write_text(to_mjcf(DESIGN, SCENARIO))
    # `python -m mujoco.viewer --mjcf=PATH` needs a display; its loader (mujoco.MjModel.from_xml_path, then
    # MjData) does not, so the test runs that loader itself
    import mujoco.viewer

    model, _, _ = mujoco.viewer._file_loader(str(path))()
    return model


def test_reloaded_model_equals_the_library_model_field_by_field(reloaded):
    lib = _library_model()
    for field in FIELDS:
        assert np.array_equal(getattr(lib, field), getattr(reloaded, field)), field
    assert _differing_arrays(lib, reloaded) == []
    for opt in ("timestep", "impratio", "cone", "integrator", "iterations", "jacobian", "noslip_iterations"):
        assert getattr(lib.opt, opt) == getattr(reloaded.opt, opt), opt
    assert np.array_equal(lib.opt.gravity, reloaded.opt.gravity)
    # the test has teeth: MjSpec.to_xml alone (6 significant digits) does not reload identically
    spec, _ = build_spec(DESIGN, SCENARIO, DEFAULT_CONSTANTS)
    plain = mujoco.MjModel.from_xml_string(spec.to_xml())
    assert {"body_mass", "body_inertia", "geom_size"} <= set(_differing_arrays(lib, plain))


def test_non_default_constants_reload_identically_too(tmp_path):
    from dataclasses import replace

    c = DEFAULT_CONSTANTS
    odd = replace(c, drive=replace(c.drive, differential_coefficient=0.7512345678901),
                  motor=replace(c.motor, gear_ratio=133.123456789, rotor_inertia=2.51234567e-7),
                  masses=replace(c.masses, femur_per_m=0.2123456789))
    path = tmp_path / "odd.xml"
    path.write_text(to_mjcf(DESIGN, SCENARIO, odd))
    assert _differing_arrays(build_model(DESIGN, SCENARIO, odd).model, mujoco.MjModel.from_xml_path(str(path))) == []


def test_every_body_has_its_inertial_written_out():
    text = to_mjcf(DESIGN, SCENARIO)
    assert 'inertiafromgeom="false"' in text
    assert text.count("<inertial ") == _library_model().nbody - 1  # every body but the world


def test_both_models_step_to_the_same_state_bit_for_bit(reloaded):
    lib = _library_model()
    d1, d2 = mujoco.MjData(lib), mujoco.MjData(reloaded)
    phases = np.linspace(0, 2 * np.pi, lib.nu, endpoint=False)
    gear = DEFAULT_CONSTANTS.motor.gear_ratio
    for k in range(200):
        ctrl = gear * 0.3 * np.sin(2 * np.pi * k * lib.opt.timestep * 2.0 + phases)  # motor-side angles [rad]
        d1.ctrl[:] = ctrl
        d2.ctrl[:] = ctrl
        mujoco.mj_step(lib, d1)
        mujoco.mj_step(reloaded, d2)
        assert np.array_equal(d1.qpos, d2.qpos), f"qpos differs at step {k + 1}"
    assert np.array_equal(d1.qvel, d2.qvel) and np.array_equal(d1.sensordata, d2.sensordata)
    assert np.abs(d1.qpos - lib.qpos0).max() > 1e-3  # it moved


def test_parameter_sheet_in_mm_with_every_mass():
    sheet = parameter_sheet(DESIGN, SCENARIO).set_index("name")
    assert sheet.loc["outer_femur_length", "unit"] == "mm"
    assert sheet.loc["outer_femur_length", "value"] == pytest.approx(DESIGN.outer_femur_length * 1e3, rel=1e-15)
    assert sheet.loc["foot_damping", "unit"] == "N·s/m"
    assert sheet.loc["foot_damping", "value"] == DESIGN.foot_damping
    lib = _library_model()
    components = sheet[sheet.section == "mass (component)"]["value"]
    assert components.sum() == pytest.approx(lib.body_subtreemass[lib.body("torso").id], rel=1e-12)
    assert sheet.loc["robot_total", "value"] == lib.body_subtreemass[lib.body("torso").id]
    assert not sheet.index.duplicated().any()
    assert sheet.loc["payload_mass", "value"] == SCENARIO.payload_kg and sheet.loc["ground_slope", "unit"] == "deg"
    assert sheet.loc["trajectory_height", "section"] == "gait"


def test_cli_export_from_summary_json(tmp_path, capsys):
    summary = tmp_path / "summary.json"
    best = {k: {"value": v, "unit": Morphology.spec(k).unit} for k, v in paper_optimum().to_dict().items()}
    summary.write_text(json.dumps({"best_fitness": 9.0, "best_parameters": best}))
    out = tmp_path / "design"
    assert main(["export", "--file", str(summary), "--set", "foot_damping=321.5", "--out", str(out),
                 "--width", "96", "--height", "72"]) == 0
    assert "mujoco.viewer --mjcf=" in capsys.readouterr().out
    expected = paper_optimum().replace(foot_damping=321.5)
    assert (out / "robot.xml").read_text() == to_mjcf(expected)
    model = mujoco.MjModel.from_xml_path(str(out / "robot.xml"))
    assert _differing_arrays(_library_model(expected, Scenario()), model) == []
    assert json.loads((out / "morphology.json").read_text()) == expected.to_dict()
    sheet = pd.read_csv(out / "parameters.csv")
    assert set(sheet.section) >= {"structure", "mass (component)", "mass (body)", "spring-damper", "gait", "scenario"}
    assert "| name" in (out / "parameters.md").read_text()
    import imageio.v3 as iio

    assert iio.imread(out / "robot.png").shape == (72, 96, 3)
    assert main(["export", "--initial", "--paper-optimum", "--out", str(out)]) == 2  # one base only
    assert main(["export", "--set", "femur=1", "--out", str(out)]) == 2


def test_export_design_without_picture(tmp_path):
    done = export_design(Morphology(), tmp_path, picture=False)
    assert done.picture is None and not (tmp_path / "robot.png").exists()
    assert mujoco.MjModel.from_xml_path(str(done.mjcf)).nu == 24
