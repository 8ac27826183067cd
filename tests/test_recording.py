"""The per-period record of a simulation (hexapod_gym.recording): its layout and what its views alias."""

import mujoco
import numpy as np
import pytest

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.model import build_model
from hexapod_gym.morphology import Morphology
from hexapod_gym.recording import STATE_SPEC, Record
from hexapod_gym.scenario import Scenario


@pytest.fixture(scope="module")
def robot():
    return build_model(Morphology(), Scenario(), DEFAULT_CONSTANTS)


def test_the_drive_views_are_the_actuator_sensor_columns_of_every_step(robot):
    m = robot.model
    rec = Record(robot, periods=3, substeps=4, planned_angles=np.zeros((3, 6, 4)))
    assert rec.step_sensors.shape == (3, 4, m.nsensordata) and rec.state.shape == (3, m.nq + m.nv)
    rec.step_sensors[1, 2] = np.arange(m.nsensordata)
    af, av = robot.sensor_actuator_force, robot.sensor_actuator_velocity
    assert np.array_equal(rec.force[1, 2], np.arange(af, af + m.nu))
    assert np.array_equal(rec.velocity[1, 2], np.arange(av, av + m.nu))
    rec.step_sensors[1, 3] = 7.0  # the period's end is its last physics step
    assert np.all(rec.period_end_sensors[1] == 7.0) and np.all(rec.period_end_sensors_view[1] == 7.0)
    with pytest.raises(ValueError, match="read-only"):
        rec.force_view[0, 0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        rec.period_end_sensors_view[0, 0] = 1.0


def test_a_saved_row_is_the_data_s_qpos_and_qvel_and_targets_start_from_the_plan(robot):
    m = robot.model
    d = mujoco.MjData(m)
    d.qpos[:] = np.linspace(0.1, 0.2, m.nq)
    d.qvel[:] = np.linspace(-1.0, 1.0, m.nv)
    plan = np.random.default_rng(0).normal(size=(2, 6, 4))
    rec = Record(robot, periods=2, substeps=4, planned_angles=plan)
    row = rec.save_state(m, d, 1)
    assert np.array_equal(rec.qpos[1], d.qpos) and np.array_equal(rec.qvel[1], d.qvel) and row is not None
    state = np.zeros(m.nq + m.nv)
    mujoco.mj_getState(m, d, state, STATE_SPEC)  # the spec the record saves with, read back by MuJoCo
    assert np.array_equal(rec.state[1], state)
    assert np.array_equal(rec.targets, plan)
    rec.targets[0, 0, 0] = 99.0  # the record's own copy: an env's override does not touch the plan
    assert plan[0, 0, 0] != 99.0
