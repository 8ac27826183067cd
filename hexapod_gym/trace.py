"""The 100 Hz record of one simulation (paper Table 3) and its pandas view.

Raw arrays are what the loop copied out of MuJoCo after each control period; everything else is
derived from them, vectorised, on first use.  Frames: *world* (z up), and the *slope frame* (x along
the walking direction on the ground plane, z the ground normal, origin at the world origin).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field
from functools import cached_property

import numpy as np

from . import electromechanics as em
from ._numerics import arcsin, arctan2, dot, rotate
from .constants import PhysicalConstants
from .layout import LEG_NAMES
from .model import UNIT_KINDS
from .morphology import Morphology
from .scenario import Scenario

__all__ = ["Trace", "JOINT_KINDS", "quat_to_rpy"]

#: Actuated joints of each leg, in the order of the angle arrays.
JOINT_KINDS: tuple[str, ...] = ("body_module", "swing", "lift", "knee")


def quat_multiply(a: np.ndarray, b: np.ndarray) -> np.ndarray:
    aw, ax, ay, az = np.moveaxis(a, -1, 0)
    bw, bx, by, bz = np.moveaxis(b, -1, 0)
    return np.stack([aw * bw - ax * bx - ay * by - az * bz,
                     aw * bx + ax * bw + ay * bz - az * by,
                     aw * by - ax * bz + ay * bw + az * bx,
                     aw * bz + ax * by - ay * bx + az * bw], axis=-1)


def quat_to_rpy(q: np.ndarray) -> np.ndarray:
    """Roll, pitch, yaw [rad] (intrinsic z-y'-x'', i.e. R = Rz(yaw)·Ry(pitch)·Rx(roll)) of unit quaternions
    (w, x, y, z)."""
    w, x, y, z = np.moveaxis(q, -1, 0)
    roll = arctan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = arcsin(np.clip(2 * (w * y - z * x), -1.0, 1.0))
    yaw = arctan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return np.stack([roll, pitch, yaw], axis=-1)


def rpy_of(w: float, x: float, y: float, z: float) -> tuple[float, float, float]:
    """:func:`quat_to_rpy` of one quaternion with Python floats (the env's per-step path, ~1 µs)."""
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    return roll, pitch, yaw


@dataclass(repr=False)
class Trace:
    """One simulation, sampled at the control rate (100 Hz) from the first settling sample on.

    Plain numpy arrays (it pickles, e.g. across a vector env's processes); the derived quantities are
    computed on first use and :meth:`to_frame` gives the pandas table.
    """

    morphology: Morphology
    scenario: Scenario
    constants: PhysicalConstants
    driver: str
    #: Gait time of each sample [s] (0 = start of the warm-up cycle).
    time: np.ndarray
    #: Measured window: samples ``[measure_start, measure_stop)``.  If the robot fell, the stop is the
    #: last recorded sample.
    measure_start: int
    measure_stop: int
    planned_stop: int
    qpos: np.ndarray
    qvel: np.ndarray
    #: Motor-shaft torques [N·m] after every physics step, (n, substeps, 24), actuators in
    #: (LEG_NAMES × UNIT_KINDS) order.
    actuator_force: np.ndarray
    actuator_velocity: np.ndarray  #: motor-shaft speeds [rad/s], (n, substeps, 24)
    sensordata: np.ndarray
    qpos_initial: np.ndarray  #: the state before the first sample (the nominal pose)
    qvel_initial: np.ndarray  #: velocities before the first sample (the robot starts at rest)
    drive_voltage_limit: np.ndarray  #: the battery voltage the drives were clamped to in each period [V], (n,)
    #: Mean battery power ``U_bat·I_sum`` of each period, the physics-rate product averaged [W], (n,)
    #: (Simulation.period_power).
    period_power: np.ndarray
    desired_angles: np.ndarray  #: (n, 6, 4) [rad], JOINT_KINDS order
    ik_failed: np.ndarray  #: (n, 6) bool
    stance: np.ndarray  #: (n, 6) bool, the gait's stance phase
    total_mass: float  #: [kg], robot and payload
    commanded_speed: float  #: [m/s]
    slope_rotation: np.ndarray  #: world ← slope frame, (3, 3)
    nominal_quat: np.ndarray  #: slope-aligned nominal body orientation (w, x, y, z)
    qpos_joint_index: np.ndarray  #: (6, 4) qpos addresses of the actuated joints
    qpos_foot_index: np.ndarray  #: (6,) qpos addresses of the foot springs
    sensor_foot_touch: np.ndarray
    sensor_body_contact: int
    #: Why the run ended early: "" (it did not), "fall_contact", "fall_tilt", "diverged".
    termination: str = ""
    #: MuJoCo warnings of the run (name → count), e.g. {"BADQACC": 1}; any warning while stepping ends the
    #: run (diverged), so these are the counts of its last period.
    warnings: dict = field(default_factory=dict)

    def __repr__(self) -> str:
        s = self.scenario
        end = f", termination={self.termination!r}" if self.termination else ""
        return (f"Trace({self.n_samples} samples at {1 / self.dt:g} Hz, slope {s.slope_deg:+g}°, payload "
                f"{s.payload_kg:g} kg, gait {s.gait!r}, window [{self.measure_start}, {self.measure_stop}){end})")

    # ---------------------------------------------------------------- status
    @property
    def n_samples(self) -> int:
        return len(self.time)

    @property
    def fell(self) -> bool:
        return self.termination.startswith("fall")

    @property
    def diverged(self) -> bool:
        return self.termination == "diverged"

    @property
    def completed(self) -> bool:
        return self.termination == ""

    @property
    def physics_steps(self) -> int:
        """The physics steps simulated (every recorded control period's substeps): the run's cost, the same on any
        host; a run that falls or diverges ends early and costs less."""
        return self.n_samples * self.constants.simulation.substeps

    @property
    def window(self) -> slice:
        return slice(self.measure_start, self.measure_stop)

    @property
    def dt(self) -> float:
        return self.constants.simulation.control_dt

    # ---------------------------------------------------------------- body
    @cached_property
    def position(self) -> np.ndarray:
        """Body (torso frame origin = geometric centre) position, world frame [m], (n, 3)."""
        return self.qpos[:, 0:3]

    @cached_property
    def position_slope(self) -> np.ndarray:
        """Body position in the slope frame [m]: x along the walking direction, z along the ground normal."""
        return rotate(self.position, self.slope_rotation)

    @cached_property
    def quaternion(self) -> np.ndarray:
        return self.qpos[:, 3:7]

    @cached_property
    def rpy(self) -> np.ndarray:
        """Roll, pitch, yaw of the body relative to its slope-aligned nominal orientation [rad], (n, 3)."""
        q0 = self.nominal_quat * np.array([1.0, -1.0, -1.0, -1.0])
        return quat_to_rpy(quat_multiply(np.broadcast_to(q0, self.quaternion.shape), self.quaternion))

    @cached_property
    def body_velocity(self) -> np.ndarray:
        """Linear velocity of the body centre in the slope frame [m/s], (n, 3)."""
        return rotate(self.qvel[:, 0:3], self.slope_rotation)

    @cached_property
    def body_acceleration(self) -> np.ndarray:
        """Mean linear acceleration of the body centre over each control period, slope frame [m/s²], (n, 3).

        ``(v_k − v_{k−1}) / Δt`` from the 100 Hz velocity samples: the exact average over the period (a box
        filter, so the physics-rate foot impacts are averaged rather than point-sampled; aliasing is reduced, not
        removed).  Gravity is not included.
        """
        v = rotate(np.vstack([self.qvel_initial[None, 0:3], self.qvel[:, 0:3]]), self.slope_rotation)
        return np.diff(v, axis=0) / self.dt

    @cached_property
    def body_contact(self) -> np.ndarray:
        return self.sensordata[:, self.sensor_body_contact] > 0

    # ---------------------------------------------------------------- electromechanics
    # 100 Hz values are means over each control period of the physics-step values.
    @cached_property
    def _current_fine(self) -> np.ndarray:
        return em.motor_current(self.actuator_force, self.constants)

    @cached_property
    def _voltage_fine(self) -> np.ndarray:
        return em.motor_voltage(self.actuator_force, self.actuator_velocity, self.constants)

    @cached_property
    def _step_battery_current(self) -> np.ndarray:
        volt = self._voltage_fine if self.driver == "pwm" else None  # linear drivers: Σ|i| only
        return em.battery_current(self._current_fine, volt, self.constants, self.driver)

    @cached_property
    def motor_current(self) -> np.ndarray:
        """Armature currents [A], (n, 24), mean over each control period."""
        return self._current_fine.mean(axis=1)

    @cached_property
    def motor_voltage(self) -> np.ndarray:
        """Motor terminal voltages [V], (n, 24), mean over each control period."""
        return self._voltage_fine.mean(axis=1)

    @cached_property
    def motor_voltage_peak(self) -> np.ndarray:
        """Largest |terminal voltage| in each control period [V], (n, 24)."""
        return np.abs(self._voltage_fine).max(axis=1)

    @cached_property
    def saturated(self) -> np.ndarray:
        """True where a drive hit its voltage limit (the battery voltage) in the period, (n, 24)."""
        return em.saturated(self.actuator_force, self.actuator_velocity, self.drive_voltage_limit, self.constants)

    @cached_property
    def leg_saturated(self) -> np.ndarray:
        """True where one of a leg's four drives hit its voltage limit in the period, (n, 6)."""
        return self.saturated.reshape(-1, 6, 4).any(axis=2)

    @cached_property
    def unit_torque(self) -> np.ndarray:
        """Motor-reductor unit output torques [N·m], (n, 24), mean over each control period."""
        return em.unit_torque(self.actuator_force, self.constants).mean(axis=1)

    @cached_property
    def unit_torque_mean_square(self) -> np.ndarray:
        """Mean of the squared unit output torque over each control period [N²·m²], (n, 24)."""
        return (em.unit_torque(self.actuator_force, self.constants) ** 2).mean(axis=1)

    @cached_property
    def joint_torque_mean_square(self) -> np.ndarray:
        """Mean of the squared joint torque over each control period [N²·m²], (n, 24), per leg (body module,
        swing, lift, knee) (``electromechanics.joint_torque``)."""
        return (em.joint_torque(em.unit_torque(self.actuator_force, self.constants), self.constants) ** 2).mean(axis=1)

    @cached_property
    def battery_current(self) -> np.ndarray:
        """``I_sum`` [A], (n,), mean over each control period."""
        return self._step_battery_current.mean(axis=1)

    @cached_property
    def battery_voltage(self) -> np.ndarray:
        """``U_bat = U₀ − R_int·I_sum`` [V], (n,), mean over each control period."""
        return em.battery_voltage(self.battery_current, self.constants)

    @property
    def battery_power(self) -> np.ndarray:
        """``U_bat·I_sum`` [W], (n,), mean over each control period of the physics-rate product (paper Eq. 2)."""
        return self.period_power

    # ---------------------------------------------------------------- legs
    @cached_property
    def actual_angles(self) -> np.ndarray:
        """Actual joint angles [rad], (n, 6, 4), JOINT_KINDS order."""
        return self.qpos[:, self.qpos_joint_index]

    @cached_property
    def foot_spring(self) -> np.ndarray:
        """Foot spring extension [m], (n, 6); negative = compressed."""
        return self.qpos[:, self.qpos_foot_index]

    @cached_property
    def foot_force(self) -> np.ndarray:
        """Normal contact force on each foot [N], (n, 6) (MuJoCo touch sensor)."""
        return self.sensordata[:, self.sensor_foot_touch]

    def tracking_error_rms(self) -> np.ndarray:
        """RMS of actual − desired angle over the measured window, per joint kind [rad], (4,)."""
        e = self.actual_angles[self.window] - self.desired_angles[self.window]
        return np.sqrt(np.mean(e**2, axis=(0, 1)))

    def displacement(self) -> float:
        """Distance travelled along the walking direction over the measured window [m]."""
        if self.measure_stop <= self.measure_start:
            return 0.0
        x = self.position_slope[:, 0]
        x0 = (x[self.measure_start - 1] if self.measure_start > 0
              else float(dot(self.qpos_initial[0:3], self.slope_rotation[:, 0])))
        return float(x[self.measure_stop - 1] - x0)

    def speed(self) -> float:
        """Mean speed along the walking direction over the measured window [m/s]."""
        n = self.measure_stop - self.measure_start
        return self.displacement() / (n * self.dt) if n > 0 else 0.0

    # ---------------------------------------------------------------- pandas
    def to_frame(self, window_only: bool = False):
        """A tidy pandas DataFrame, one row per 100 Hz sample (paper Table 3's outputs)."""
        import pandas as pd

        names: list[str] = ["time"]
        blocks: list[np.ndarray] = [self.time[:, None]]

        def add(prefix_names, values):
            names.extend(prefix_names)
            blocks.append(np.asarray(values, dtype=float).reshape(self.n_samples, -1))

        add([f"pos_{a}" for a in "xyz"], self.position)
        add([f"slope_pos_{a}" for a in "xyz"], self.position_slope)
        add([f"quat_{a}" for a in "wxyz"], self.quaternion)
        add(["roll", "pitch", "yaw"], self.rpy)
        add([f"acc_{a}" for a in "xyz"], self.body_acceleration)
        add(["U_bat", "I_sum", "P_bat"], np.c_[self.battery_voltage, self.battery_current, self.battery_power])
        units = [f"{leg}_{u}" for leg in LEG_NAMES for u in UNIT_KINDS]
        add([f"v_{u}" for u in units], self.motor_voltage)
        add([f"i_{u}" for u in units], self.motor_current)
        add([f"tau_{u}" for u in units], self.unit_torque)
        joints = [f"{leg}_{j}" for leg in LEG_NAMES for j in JOINT_KINDS]
        add([f"q_des_{j}" for j in joints], self.desired_angles)
        add([f"q_{j}" for j in joints], self.actual_angles)
        add([f"foot_force_{leg}" for leg in LEG_NAMES], self.foot_force)
        df = pd.DataFrame(np.hstack(blocks), columns=names)
        idx = np.arange(self.n_samples)
        df.insert(1, "measured", (idx >= self.measure_start) & (idx < self.measure_stop))
        flags = pd.DataFrame(self.ik_failed.astype(bool), columns=[f"ik_fail_{leg}" for leg in LEG_NAMES])
        df = pd.concat([df, flags], axis=1)
        return df[df["measured"]].reset_index(drop=True) if window_only else df
