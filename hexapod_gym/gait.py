"""The walking algorithm: gait schedules, foot trajectories and the per-sample joint targets (paper §3, §4.4).

Runs at the control rate (100 Hz, paper §3).  Because the built-in gait is open loop in the body frame,
the whole episode's joint targets are computed at once, before the physics starts; the simulation loop
only reads them.

Foot trajectory of each leg over one cycle, body frame, relative to its trajectory centre
(``LegLayout.slope_centres``):

* stance (a fraction ``duty`` of the cycle): a straight line of length ``trajectory_length`` along −x at
  constant speed, ``x: +L/2 → −L/2``, ``z = 0``, so the body advances at ``v = L / (duty·T)``;
* swing: ``x`` a cubic Hermite from −L/2 to +L/2 whose end velocities equal the stance velocity (the foot
  leaves and meets the ground at zero horizontal speed relative to it; it overshoots ±L/2 by 0.6 % of L for
  the wave, 2.9 % for the ripple and 8.9 % for the tripod gait), and a lift of ``trajectory_height`` over
  ``s ∈ [0, 1]``: ``z = h·sin πs`` or ``z = h·(1 − cos 2πs)/2`` (``WalkingConstants.swing_profile``).

The protocol: settle (targets held at the gait's first sample), ``warmup_cycles`` cycles, then
``measured_cycles`` cycles.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ._numerics import cos, sin
from .constants import PhysicalConstants
from .kinematics import leg_fk, leg_ik
from .layout import LegLayout
from .morphology import Morphology
from .scenario import GAITS, SWING_START, Scenario

__all__ = ["SWING_START", "GaitPlan", "foot_trajectory", "plan_gait", "commanded_speed"]

def commanded_speed(m: Morphology, scenario: Scenario, period_s: float) -> float:
    """Body speed the gait commands along its walking direction: ``L / (duty·T)`` [m/s]."""
    return m.trajectory_length / (GAITS[scenario.gait] * period_s)


def foot_trajectory(t, period_s: float, gait: str, length: float, height: float, profile: str = "cosine"):
    """Foot offsets from the trajectory centres at times ``t`` [s], shape ``(len(t), 6, 3)``, and the stance mask.

    ``profile``: the swing's vertical profile (``WalkingConstants.swing_profile``).

    Before ``t = 0`` (settling) the feet hold their ``t = 0`` positions.
    """
    t = np.maximum(np.asarray(t, dtype=float), 0.0)[:, None]
    duty = GAITS[gait]
    swing_frac = 1.0 - duty
    u = np.mod(t / period_s - SWING_START[gait][None, :], 1.0)
    in_swing = u < swing_frac
    s = np.where(in_swing, u / swing_frac, 0.0)
    w = np.where(in_swing, 0.0, (u - swing_frac) / duty)
    # Swing: cubic Hermite from −L/2 to +L/2 whose end velocities equal the stance velocity, so the foot
    # leaves and meets the ground at zero speed relative to it.
    m = -length * swing_frac / duty
    s2 = s * s
    s3 = s2 * s  # not s**3: NumPy's power has CPU-specific kernels (see _numerics)
    h00, h10, h01, h11 = 2 * s3 - 3 * s2 + 1, s3 - 2 * s2 + s, -2 * s3 + 3 * s2, s3 - s2
    x_swing = -length / 2 * h00 + m * h10 + length / 2 * h01 + m * h11
    x = np.where(in_swing, x_swing, length / 2 - length * w)
    z_swing = height * sin(np.pi * s) if profile == "sine" else height * (1 - cos(2 * np.pi * s)) / 2
    z = np.where(in_swing, z_swing, 0.0)
    out = np.zeros(t.shape[:1] + (6, 3))
    out[..., 0] = x
    out[..., 2] = z
    return out, ~in_swing


@dataclass(frozen=True)
class GaitPlan:
    """Joint targets for every control sample of one evaluation (arrays over samples × legs)."""

    #: Sample times [s], gait time (0 = start of the warm-up cycle; negative while settling).
    time: np.ndarray
    #: Index of the first sample of the measured window and one past its last.
    measure_start: int
    measure_stop: int
    #: Index of the first gait sample (end of settling).
    gait_start: int
    #: Joint targets after clamping [rad], (n, 6) each.
    body_module: np.ndarray
    swing: np.ndarray
    lift: np.ndarray
    knee: np.ndarray
    #: Commanded foot-centre positions in the body frame [m], (n, 6, 3), before clamping.
    foot_target: np.ndarray
    #: True where the leg's IK had to clamp the target (n, 6).
    ik_failed: np.ndarray
    #: True where the leg is in its stance phase (n, 6).
    stance: np.ndarray
    commanded_speed: float

    @property
    def n_samples(self) -> int:
        return len(self.time)


def _protocol(constants: PhysicalConstants, period_s: float | None, measured_cycles: int | None,
              warmup_cycles: int | None) -> tuple[float, int, int, int, int]:
    """``(period, n_settle, n_cycle, n_warm, n_meas)`` of the protocol: its cycle period [s] and its control periods
    of settling, per cycle, and its warm-up and measured cycles."""
    sim = constants.simulation
    period = sim.cycle_period_s if period_s is None else float(period_s)
    n_meas = sim.measured_cycles if measured_cycles is None else int(measured_cycles)
    n_warm = sim.warmup_cycles if warmup_cycles is None else int(warmup_cycles)
    dt = sim.control_dt
    n_settle = int(round(sim.settle_s / dt))
    n_cycle = int(round(period / dt))
    if abs(n_cycle * dt - period) > 1e-9:
        raise ValueError(f"cycle_period_s = {period} s must be a whole number of {dt} s control periods")
    return period, n_settle, n_cycle, n_warm, n_meas


def protocol_steps(constants: PhysicalConstants, period_s: float | None = None, measured_cycles: int | None = None,
                   warmup_cycles: int | None = None) -> int:
    """Control periods of the whole protocol (settle, warm-up and measured cycles): a gait plan's ``n_samples``,
    the same for every morphology and scenario."""
    _, n_settle, n_cycle, n_warm, n_meas = _protocol(constants, period_s, measured_cycles, warmup_cycles)
    return n_settle + (n_warm + n_meas) * n_cycle


def plan_gait(m: Morphology, scenario: Scenario, layout: LegLayout, constants: PhysicalConstants,
              period_s: float | None = None, measured_cycles: int | None = None,
              warmup_cycles: int | None = None) -> GaitPlan:
    period, n_settle, n_cycle, n_warm, n_meas = _protocol(constants, period_s, measured_cycles, warmup_cycles)
    dt = constants.simulation.control_dt
    n_total = protocol_steps(constants, period_s, measured_cycles, warmup_cycles)
    k = np.arange(n_total)
    # The target of control period k is the trajectory at the end of that period; the drives ramp to it
    # over the period (first-order hold, ``Simulation.advance``).
    time = (k - n_settle + 1) * dt

    offsets, stance = foot_trajectory(time, period, scenario.gait, m.trajectory_length, m.trajectory_height,
                                      constants.walking.swing_profile)
    centres = layout.slope_centres(scenario.slope_rad)
    foot_body = centres[None, :, :] + offsets

    # Body frame → leg frame: undo the 4th-DOF rotation about the body's y axis (angle = slope).
    q4 = scenario.slope_rad
    rel = foot_body - layout.attachment[None, :, :]
    c, s = math.cos(q4), math.sin(q4)
    leg = np.empty_like(rel)
    leg[..., 0] = c * rel[..., 0] - s * rel[..., 2]
    leg[..., 1] = rel[..., 1]
    leg[..., 2] = s * rel[..., 0] + c * rel[..., 2]
    ik = leg_ik(leg, layout.femur_length[None, :], layout.tibia_length[None, :], layout.side[None, :],
                constants.joint_limits)
    lim = constants.joint_limits.body_module
    q4_c = min(max(q4, lim[0]), lim[1])
    body_failed = abs(q4_c - q4) > 1e-12

    measure_start = n_settle + n_warm * n_cycle
    return GaitPlan(
        time=time,
        measure_start=measure_start,
        measure_stop=n_total,
        gait_start=n_settle,
        body_module=np.full((n_total, 6), q4_c),
        swing=ik.swing,
        lift=ik.lift,
        knee=ik.knee,
        foot_target=foot_body,
        ik_failed=ik.failed | body_failed,
        stance=stance,
        commanded_speed=commanded_speed(m, scenario, period),
    )


def planned_foot_positions(plan: GaitPlan, layout: LegLayout) -> np.ndarray:
    """Foot centres (body frame) that the clamped joint targets actually reach, (n, 6, 3)."""
    leg = leg_fk(plan.swing, plan.lift, plan.knee, layout.femur_length[None, :], layout.tibia_length[None, :],
                 layout.side[None, :])
    q4 = plan.body_module
    c, s = cos(q4), sin(q4)
    rel = np.empty_like(leg)
    rel[..., 0] = c * leg[..., 0] + s * leg[..., 2]
    rel[..., 1] = leg[..., 1]
    rel[..., 2] = -s * leg[..., 0] + c * leg[..., 2]
    return rel + layout.attachment[None, :, :]
