"""Motor, driver and battery equations (paper §3, Eq. 2), as pure array functions.

Motor side (one of 24 identical units; ``force`` and ``velocity`` are MuJoCo's ``actuator_force`` and
``actuator_velocity``, i.e. the motor-shaft torque [N·m] and speed [rad/s]):

* armature current ``i = τ / (η·Kt)`` [A], η the gearhead efficiency (``MotorConstants``; inductance
  negligible at the 0.5 ms step);
* terminal voltage ``v = R·i + Ke·ω`` [V];
* unit output torque ``τ_out = N·τ`` [N·m] (N = 134).

Battery (paper Table 2): ``U_bat = U₀ − R_int·I_sum``.  Battery current:

* ``driver="linear"`` (default): linear drivers draw each armature current from the battery,
  ``I_sum = Σ|i_k|``;
* ``driver="pwm"``: ideal switching drivers draw the electrical input power,
  ``P = Σ max(v_k·i_k, 0)`` and ``I_sum`` solves ``(U₀ − R_int·I)·I = P``.
"""

from __future__ import annotations

import numpy as np

from ._numerics import mean_product
from .constants import PhysicalConstants

__all__ = ["DRIVERS", "period_mean_current",
           "motor_current", "motor_voltage", "unit_torque", "joint_torque", "saturated", "battery_current",
           "battery_voltage", "drive_voltage_limit", "linear_step_current", "Supply"]

DRIVERS = ("linear", "pwm")


def motor_current(force, c: PhysicalConstants) -> np.ndarray:
    return np.asarray(force) / c.motor.output_torque_constant


def motor_voltage(force, velocity, c: PhysicalConstants) -> np.ndarray:
    return c.motor.resistance_ohm * motor_current(force, c) + c.motor.backemf_constant * np.asarray(velocity)


def unit_torque(force, c: PhysicalConstants) -> np.ndarray:
    return c.motor.gear_ratio * np.asarray(force)


def joint_torque(unit_torques, c: PhysicalConstants) -> np.ndarray:
    """The torques the drives apply at the joints, from the 24 units' torques (last axis, LEG_NAMES × UNIT_KINDS).

    Same layout, per leg (body module, swing, lift, knee): the body-module and knee joints have a unit of their
    own; the differential's two units A and B drive swing and lift together, ``[τ_swing, τ_lift] = Gᵀ·[τ_A, τ_B]``
    (virtual work: the units' output angles are ``G·[swing, lift]``, ``G = g·[[1, 1], [1, −1]]``), so
    ``τ_swing = g·(τ_A + τ_B)`` and ``τ_lift = g·(τ_A − τ_B)``.  Linear: motor-side torques give motor-side
    joint torques (times the gear ratio, the output side).
    """
    u = np.asarray(unit_torques, dtype=float)
    g = c.drive.differential_coefficient
    legs = u.reshape(*u.shape[:-1], 6, 4)
    out = legs.copy()
    out[..., 1] = g * (legs[..., 1] + legs[..., 2])
    out[..., 2] = g * (legs[..., 1] - legs[..., 2])
    return out.reshape(u.shape)


def saturated(force, velocity, voltage_limit, c: PhysicalConstants) -> np.ndarray:
    """Which drives reached their voltage limit in a control period: ``(..., substeps, 24)`` torques and speeds
    and the period's clamp ``(...)`` [V] in, ``(..., 24)`` bool out — the largest |terminal voltage| of the
    period's physics steps at the clamp (to 1e-9 relative: the clamp itself, not a tolerance)."""
    peak = np.abs(motor_voltage(force, velocity, c)).max(axis=-2)
    return peak >= np.asarray(voltage_limit)[..., None] * (1 - 1e-9)


def battery_current(current, voltage, c: PhysicalConstants, driver: str = "linear") -> np.ndarray:
    """Battery current ``I_sum`` [A] from per-motor currents and voltages (last axis = motors; the voltages
    are used by ``driver="pwm"`` only and may be ``None`` for ``"linear"``)."""
    if driver == "linear":
        return np.abs(current).sum(axis=-1)
    if driver == "pwm":
        power = np.maximum(np.asarray(voltage) * np.asarray(current), 0.0).sum(axis=-1)
        u0, r = c.battery.open_circuit_voltage, c.battery.internal_resistance_ohm
        disc = np.maximum(u0 * u0 - 4.0 * r * power, 0.0)  # beyond the battery's maximum power: I = U₀/2R
        return (u0 - np.sqrt(disc)) / (2.0 * r)
    raise ValueError(f"driver {driver!r} is unknown; valid: {', '.join(DRIVERS)}")


def battery_voltage(i_sum, c: PhysicalConstants) -> np.ndarray:
    """Terminal voltage ``U_bat = U₀ − R_int·I_sum`` [V] (paper Table 2: 12 V, 0.2 Ω)."""
    return c.battery.open_circuit_voltage - c.battery.internal_resistance_ohm * np.asarray(i_sum)


def period_mean_current(step_current: np.ndarray) -> np.ndarray:
    """A period's mean battery current [A] from its current after each physics step (last axis: the steps; one
    row per simulation of a batch), with the same bits for one simulation and for a batch's rows."""
    return np.add.reduce(step_current, axis=-1) / step_current.shape[-1]


def drive_voltage_limit(i_mean, u_open, r_int):
    """The drives' voltage clamp for the next control period [V]: the battery's terminal voltage at the
    period's mean current, ``U₀ − R_int·Ī``, within ``[0, U₀]`` (a battery cannot drive its terminals below
    0 V, whatever the drives ask).  Floats or arrays (one per simulation of a batch), with the same bits."""
    return np.minimum(np.maximum(u_open - r_int * i_mean, 0.0), u_open)


def linear_step_current(force, kt, *, out: np.ndarray | None = None, work: np.ndarray | None = None) -> np.ndarray:
    """The linear drivers' battery current ``Σ|τ|/(η·Kt)`` [A] over the last axis (the drives) of the motor-shaft
    torques ``force``, in the simulation loop's order (one division per step).  ``kt``: ``η·Kt``, a float or an
    array broadcasting against the result (one per simulation of a batch).  ``out`` (the result's shape) and
    ``work`` (``force``'s shape): buffers for the in-place form, with the same bits."""
    if out is None:
        return np.add.reduce(np.abs(force), axis=-1) / kt
    np.add.reduce(np.abs(force, out=work), axis=-1, out=out)  # add.reduce is ndarray.sum, minus a wrapper
    out /= kt
    return out


class Supply:
    """The battery and drivers of one running simulation: the battery current after each physics step, the
    next period's drive voltage limit, and the mean battery power of each period — the equations above, in
    the forms the simulation loop steps with.

    The loop's linear-driver current is ``Σ|τ|/(η·Kt)`` (one division per step, in place), the same
    quantity as ``battery_current(motor_current(τ), …)`` = ``Σ|τ/(η·Kt)|`` up to rounding; the loop keeps
    its order (every recorded run depends on its bits), the objectives (``Trace``) theirs.
    """

    def __init__(self, constants: PhysicalConstants, driver: str = "linear"):
        if driver not in DRIVERS:
            raise ValueError(f"driver {driver!r} is unknown; valid: {', '.join(DRIVERS)}")
        self.constants, self.driver = constants, driver
        self.kt = constants.motor.output_torque_constant  # armature current = actuator force / (η·Kt)
        self.u_open = constants.battery.open_circuit_voltage
        self.r_int = constants.battery.internal_resistance_ohm

    def step_current(self, force: np.ndarray, velocity: np.ndarray | None = None, *, out: np.ndarray | None = None,
                     work: np.ndarray | None = None) -> np.ndarray:
        """Battery current [A] after each physics step from the drives' motor-shaft torques ``force`` and
        speeds ``velocity`` (last axis: the drives; ``velocity`` is read by the PWM driver only).  ``out``
        (the result's shape) and ``work`` (``force``'s shape): buffers for the linear driver's in-place form."""
        if self.driver == "linear":
            return linear_step_current(force, self.kt, out=out, work=work)
        i = battery_current(force / self.kt, motor_voltage(force, velocity, self.constants), self.constants, "pwm")
        if out is None:
            return i
        out[...] = i
        return out

    def voltage_limit(self, i_mean):
        """The next period's drive voltage clamp from this period's mean battery current (``drive_voltage_limit``)."""
        return drive_voltage_limit(i_mean, self.u_open, self.r_int)

    def period_power(self, step_current: np.ndarray) -> np.ndarray:
        """Mean battery power ``U_bat·I_sum`` of each period [W] from its battery current after each physics
        step, ``(periods, substeps)`` → ``(periods,)``."""
        return mean_product(self.u_open - step_current * self.r_int, step_current)

    def last_power(self, step_current: np.ndarray, i_mean: float) -> float:
        """Mean battery power of one period, ``U₀·Ī − R·mean(i²)``, from its currents after each step and their
        mean: ``period_power`` up to rounding, without recomputing (the envs' per-step rewards)."""
        return self.u_open * i_mean - self.r_int * float(mean_product(step_current, step_current))
