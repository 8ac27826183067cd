"""Analytic forward and inverse kinematics of one Szabad(ka)-III leg (paper §2).

Leg frame: origin at the hip (coxa length 0: swing and lift share one point), after the 4th-DOF
body-module joint; x forward, y to the left, z up.  ``side`` is +1 for a left leg, −1 for a right one,
so ``side·y`` points outward.  Joint conventions, the same on both sides:

* ``swing`` ψ about the leg's vertical axis, + moves the foot forward;
* ``lift`` α of the femur about the horizontal axis, + raises the femur (0 = femur horizontal);
* ``knee`` β, 0 = tibia in line with the femur, + bends the tibia down.

In the leg's vertical plane (radial distance ρ outward, height z) the foot centre is
``ρ = Lf·cos α + Lt·cos(α − β)``, ``z = Lf·sin α + Lt·sin(α − β)``, and ``x = ρ·sin ψ``,
``y = side·ρ·cos ψ``.  The IK takes the knee-up ("M-shape") solution.

A target that the leg cannot reach, or that needs a joint beyond its limit, is clamped to a
feasible pose (the distance to the nearest reachable shell along the same ray, then each joint to its
range) and flagged as an IK failure, which the dexterity objective counts (paper Eq. 5).
Everything is vectorised over any leading shape.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ._numerics import arccos, arctan2, cos, hypot, sin
from .constants import JointLimits

__all__ = ["IKResult", "leg_fk", "leg_ik"]

#: Tolerance below which a clamp is numerical noise, not an IK failure [rad or m].
_TOL = 1e-9


@dataclass(frozen=True)
class IKResult:
    swing: np.ndarray
    lift: np.ndarray
    knee: np.ndarray
    #: True where the target had to be clamped (unreachable or beyond a joint limit).
    failed: np.ndarray


def leg_fk(swing, lift, knee, femur_length, tibia_length, side) -> np.ndarray:
    """Foot-centre position(s) in the leg frame, shape ``(..., 3)`` [m]."""
    swing, lift, knee = np.asarray(swing, float), np.asarray(lift, float), np.asarray(knee, float)
    rho = femur_length * cos(lift) + tibia_length * cos(lift - knee)
    z = femur_length * sin(lift) + tibia_length * sin(lift - knee)
    x = rho * sin(swing)
    y = side * rho * cos(swing)
    return np.stack(np.broadcast_arrays(x, y, z), axis=-1)


def leg_ik(target, femur_length, tibia_length, side, limits: JointLimits) -> IKResult:
    """Joint angles that put the foot centre at ``target`` (``(..., 3)``, leg frame) [rad].

    ``femur_length``, ``tibia_length`` and ``side`` broadcast against ``target[..., 0]``.
    """
    p = np.asarray(target, dtype=float)
    x, y, z = p[..., 0], p[..., 1], p[..., 2]
    lf = np.asarray(femur_length, float)
    lt = np.asarray(tibia_length, float)
    side = np.asarray(side, float)

    outward = side * y
    swing = arctan2(x, outward)
    rho = hypot(x, y)

    d = hypot(rho, z)
    d_min = np.abs(lf - lt) + _TOL
    d_max = lf + lt - _TOL
    unreachable = (d > d_max) | (d < d_min)
    d_c = np.clip(d, d_min, d_max)
    elevation = arctan2(z, rho)
    cos_interior = (lf**2 + lt**2 - d_c**2) / (2 * lf * lt)
    knee = np.pi - arccos(np.clip(cos_interior, -1.0, 1.0))
    cos_femur = (lf**2 + d_c**2 - lt**2) / (2 * lf * d_c)
    lift = elevation + arccos(np.clip(cos_femur, -1.0, 1.0))

    swing_c = np.clip(swing, *limits.swing)
    lift_c = np.clip(lift, *limits.lift)
    knee_c = np.clip(knee, *limits.knee)
    beyond = (
        (np.abs(swing_c - swing) > _TOL) | (np.abs(lift_c - lift) > _TOL) | (np.abs(knee_c - knee) > _TOL)
    )
    return IKResult(swing=swing_c, lift=lift_c, knee=knee_c, failed=unreachable | beyond)
