"""Where the six legs are and where their feet walk, from a morphology (paper §4.2, Fig. 5).

Legs are named as in the hexapod literature: ``L1 L2 L3`` on the left (front, middle, rear) and
``R1 R2 R3`` on the right.  Front and rear legs share the *outer* parameters (lateral-axis symmetry,
paper §4.3.1); the middle legs use the *inner* ones.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import PhysicalConstants
from .morphology import Morphology

__all__ = ["LEG_NAMES", "LegLayout", "leg_layout"]

LEG_NAMES: tuple[str, ...] = ("L1", "L2", "L3", "R1", "R2", "R3")
_SIDE = np.array([1.0, 1.0, 1.0, -1.0, -1.0, -1.0])
_IS_OUTER = np.array([True, False, True, True, False, True])
#: +1 front, 0 middle, −1 rear.
_FORE_AFT = np.array([1.0, 0.0, -1.0, 1.0, 0.0, -1.0])


@dataclass(frozen=True)
class LegLayout:
    """Per-leg geometry, arrays of shape (6,) or (6, 3), body frame, metres."""

    side: np.ndarray  #: +1 left, −1 right
    is_outer: np.ndarray  #: front/rear legs (outer parameters)
    attachment: np.ndarray  #: hip (coxa) points on the body, (6, 3)
    femur_length: np.ndarray
    tibia_length: np.ndarray
    #: Centre of each foot trajectory on flat ground: the foot-*centre* position in the body frame at
    #: mid-stance, (6, 3).  Its z is ``−body_height + foot_radius`` (the sphere touches the ground), below the
    #: body centre or below the leg's coxa (``WalkingConstants.foot_height_reference``); its y is the Y offset
    #: from the centre line or from the coxa (``WalkingConstants.y_offset_reference``).
    trajectory_centre: np.ndarray
    body_width: float

    def slope_centres(self, slope_rad: float) -> np.ndarray:
        """Trajectory centres on a slope, with each leg's axis aligned with gravity (paper §4.4).

        The 4th DOF turns the leg module by the slope angle so its vertical axis is along gravity; the
        stance line stays parallel to the ground (body x) and its centre moves by ``(z_foot − z_hip)·tan(slope)``
        along the body x axis — downhill on an uphill slope, which moves the centre of gravity forward over
        the feet.  With a zero trajectory x offset the centre is on the hip's plumb line; an offset keeps its
        length along the ground.
        """
        c = self.trajectory_centre.copy()
        c[:, 0] += (c[:, 2] - self.attachment[:, 2]) * math.tan(slope_rad)
        return c


def leg_layout(m: Morphology, constants: PhysicalConstants) -> LegLayout:
    g = constants.geometry
    half_span = g.leg_span_x / 2
    y_dist = np.where(_IS_OUTER, m.outer_leg_y_distance, m.inner_leg_y_distance)
    attach = np.zeros((6, 3))
    attach[:, 0] = np.where(_IS_OUTER, _FORE_AFT * half_span, m.inner_coxa_x_offset)
    attach[:, 1] = _SIDE * y_dist / 2
    attach[:, 2] = np.where(_IS_OUTER, 0.0, m.inner_coxa_z_offset)

    conv = constants.walking
    centre = np.zeros((6, 3))
    # Outer x offset +: front feet forward and rear feet backward ("away"), or both forward.
    outer_dir = _FORE_AFT if conv.outer_x_offset == "away" else np.ones(6)
    centre[:, 0] = attach[:, 0] + np.where(_IS_OUTER, outer_dir * m.outer_trajectory_x_offset,
                                           m.inner_trajectory_x_offset)
    y_offset = np.where(_IS_OUTER, m.outer_trajectory_y_offset, m.inner_trajectory_y_offset)
    centre[:, 1] = _SIDE * (y_offset + (np.abs(attach[:, 1]) if conv.y_offset_reference == "hip" else 0.0))
    centre[:, 2] = -m.body_height + g.foot_radius + (attach[:, 2] if conv.foot_height_reference == "hip" else 0.0)

    return LegLayout(
        side=_SIDE.copy(),
        is_outer=_IS_OUTER.copy(),
        attachment=attach,
        femur_length=np.where(_IS_OUTER, m.outer_femur_length, m.inner_femur_length),
        tibia_length=np.where(_IS_OUTER, m.outer_tibia_length, m.inner_tibia_length),
        trajectory_centre=centre,
        body_width=max(m.outer_leg_y_distance, m.inner_leg_y_distance) + g.body_width_margin,
    )
