"""The record of a running simulation: pre-allocated buffers, one row per control period.

Per period: the body and joint state once (100 Hz, paper §3), MuJoCo's sensordata after every physics step
(the energy integrates the battery power at the physics rate; the motor torques and speeds are views of it,
the 100 Hz sensor record is each period's last step), the period's drive voltage limit and the joint targets
commanded.  ``Simulation`` fills row ``k`` as period ``k`` runs; its ``trace()`` is the filled rows.
"""

from __future__ import annotations

import mujoco
import numpy as np

from .model import RobotModel

__all__ = ["Record", "STATE_SPEC"]

#: the ``mujoco.mjtState`` bits of a row of ``Record.state`` (qpos and qvel)
STATE_SPEC = int(mujoco.mjtState.mjSTATE_QPOS | mujoco.mjtState.mjSTATE_QVEL)


class Record:
    """The buffers of one simulation's ``periods`` control periods of ``substeps`` physics steps each."""

    def __init__(self, robot: RobotModel, periods: int, substeps: int, planned_angles: np.ndarray):
        m = robot.model
        #: (qpos, qvel) after each period (one ``mj_getState`` per period, ``STATE_SPEC``)
        self.state = np.zeros((periods, m.nq + m.nv))
        self.qpos = self.state[:, :m.nq]
        self.qvel = self.state[:, m.nq:]
        #: sensordata after every physics step, (periods, substeps, nsensordata)
        self.step_sensors = np.zeros((periods, substeps, m.nsensordata))
        af, av = robot.sensor_actuator_force, robot.sensor_actuator_velocity
        #: motor-shaft torque and speed of each drive after every physics step (views of ``step_sensors``)
        self.force = self.step_sensors[:, :, af:af + m.nu]
        self.velocity = self.step_sensors[:, :, av:av + m.nu]
        #: sensordata at each period's end (a view: its last physics step)
        self.period_end_sensors = self.step_sensors[:, -1, :]
        #: each period's drive voltage clamp [V]
        self.voltage_limit = np.zeros(periods)
        #: the joint targets actually commanded (the built-in gait's unless an env overrides them)
        self.targets = planned_angles.copy()
        # MuJoCo's rollout writes into a row only if it is C-contiguous float64 (else into a silent copy)
        if not (self.step_sensors[0].flags.c_contiguous and self.step_sensors.dtype == np.float64):
            raise RuntimeError("the step sensors must be C-contiguous float64 rows (rollout writes them in place)")
        # read-only views for the simulation's public read API
        self.period_end_sensors_view, self.force_view = self.period_end_sensors.view(), self.force.view()
        self.velocity_view, self.voltage_limit_view = self.velocity.view(), self.voltage_limit.view()
        for view in (self.period_end_sensors_view, self.force_view, self.velocity_view, self.voltage_limit_view):
            view.flags.writeable = False

    def save_state(self, model: mujoco.MjModel, data: mujoco.MjData, k: int) -> np.ndarray:
        """Copy ``data``'s (qpos, qvel) into row ``k``; returns the row."""
        row = self.state[k]
        mujoco.mj_getState(model, data, row, STATE_SPEC)
        return row

