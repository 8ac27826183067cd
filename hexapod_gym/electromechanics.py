"""Motor, driver and battery equations (paper §3, Eq. 2; SPEC §2), as pure array functions.

Motor side (one of 24 identical units; ``force`` and ``velocity`` are MuJoCo's ``actuator_force`` and
``actuator_velocity``, i.e. the motor-shaft torque [N·m] and speed [rad/s]):

* armature current ``i = τ / (η·Kt)`` [A], η the gearhead efficiency (``MotorConstants``; inductance
  negligible at the 0.5 ms step, SPEC §2);
* terminal voltage ``v = R·i + Ke·ω`` [V];
* unit output torque ``τ_out = N·τ`` [N·m] (N = 134).

Battery (paper Table 2): ``U_bat = U₀ − R_int·I_sum``.  Battery current (SPEC §2):

* ``driver="linear"`` (default): linear drivers draw each armature current from the battery,
  ``I_sum = Σ|i_k|``;
* ``driver="pwm"``: ideal switching drivers draw the electrical input power,
  ``P = Σ max(v_k·i_k, 0)`` and ``I_sum`` solves ``(U₀ − R_int·I)·I = P``.
"""

from __future__ import annotations

import numpy as np

from .constants import PhysicalConstants

__all__ = ["DRIVERS", "motor_current", "motor_voltage", "unit_torque", "battery_current", "battery_voltage",
           "drive_voltage_limit"]

DRIVERS = ("linear", "pwm")


def motor_current(force, c: PhysicalConstants) -> np.ndarray:
    return np.asarray(force) / c.motor.output_torque_constant


def motor_voltage(force, velocity, c: PhysicalConstants) -> np.ndarray:
    return c.motor.resistance_ohm * motor_current(force, c) + c.motor.backemf_constant * np.asarray(velocity)


def unit_torque(force, c: PhysicalConstants) -> np.ndarray:
    return c.motor.gear_ratio * np.asarray(force)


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


def drive_voltage_limit(i_mean, u_open, r_int):
    """The drives' voltage clamp for the next control period [V]: the battery's terminal voltage at the
    period's mean current, ``U₀ − R_int·Ī``, within ``[0, U₀]`` (a battery cannot drive its terminals below
    0 V, whatever the drives ask).  Floats or arrays (one per simulation of a batch), with the same bits."""
    return np.minimum(np.maximum(u_open - r_int * i_mean, 0.0), u_open)
