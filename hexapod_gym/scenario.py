"""Scenarios: the terrain, load and gait a morphology is evaluated on (paper §4.4)."""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .constants import DEFAULT_CONSTANTS

__all__ = ["GAITS", "SWING_START", "Scenario"]

#: Gaits of the walking algorithm (paper §3): name → duty factor (fraction of the cycle on the ground).
GAITS: dict[str, float] = {"ripple": 2.0 / 3.0, "tripod": 1.0 / 2.0, "wave": 5.0 / 6.0}
#: Phase (fraction of the cycle) at which each leg's swing starts, legs in ``LEG_NAMES`` order
#: (L1 L2 L3 R1 R2 R3).  Ripple: on each side rear → middle → front, one leg of each side in the air,
#: the right side half a cycle behind the left (paper §4.4: four feet on the ground, two in the air, one
#: per side).  Tripod: {L1, R2, L3} and {R1, L2, R3} alternate.  Wave: one leg at a time, L3 L2 L1 R3 R2 R1.
SWING_START: dict[str, np.ndarray] = {
    "ripple": np.array([2 / 3, 1 / 3, 0.0, 1 / 6, 5 / 6, 1 / 2]),
    "tripod": np.array([0.0, 1 / 2, 0.0, 1 / 2, 0.0, 1 / 2]),
    "wave": np.array([2 / 6, 1 / 6, 0.0, 5 / 6, 4 / 6, 3 / 6]),
}

#: Slopes beyond this cannot be walked by a 4-DOF leg whose body joint is limited to ±45° [deg].
MAX_SLOPE_DEG = 45.0
#: Payload limit [kg].  Assumed: the paper's design load is 2 kg and its validation grid goes to 2.5 kg;
#: 10 kg (5× the design load) leaves room for stress tests while catching unit mistakes (grams for kg).
#: The payload is a box of fixed size (``MassConstants.payload_size``); only its mass matters.
MAX_PAYLOAD_KG = 10.0
#: Friction limit.  Assumed: far above any real foot–ground pair (dry rubber on concrete ≈ 1, the paper's
#: value); it only catches typos.
MAX_FRICTION = 10.0


def _check(name: str, value, lo: float, hi: float, unit: str, lo_open: bool = False) -> float:
    if isinstance(value, bool) or not isinstance(value, (int, float)) and not hasattr(value, "__float__"):
        raise ValueError(f"scenario {name} must be a real number, got {value!r}")
    try:
        v = float(value)
    except (OverflowError, TypeError, ValueError):
        raise ValueError(f"scenario {name} must be a real number within [{lo:g}, {hi:g}] {unit}, got a "
                         f"{type(value).__name__} that does not convert to a float") from None
    bad = not math.isfinite(v) or v > hi or (v <= lo if lo_open else v < lo)
    if bad:
        left = "(" if lo_open else "["
        raise ValueError(f"scenario {name} = {value!r} is outside the valid range {left}{lo:g}, {hi:g}] {unit}")
    return v


@dataclass(frozen=True)
class Scenario:
    """One test environment.

    ``slope_deg``: ground inclination in the walking direction, + uphill [deg].  The ground plane is
    tilted; gravity stays −z.  ``payload_kg``: a box on top of the body [kg].  ``friction``: foot–ground
    Coulomb coefficient (paper: 1.0, dry rubber on concrete).  ``gait``: ``ripple`` (paper default),
    ``tripod`` or ``wave``.
    """

    slope_deg: float = 0.0
    payload_kg: float = 0.0
    friction: float = DEFAULT_CONSTANTS.friction.foot_ground
    gait: str = "ripple"

    def __post_init__(self) -> None:
        object.__setattr__(self, "slope_deg", _check("slope_deg", self.slope_deg, -MAX_SLOPE_DEG, MAX_SLOPE_DEG, "deg"))
        object.__setattr__(self, "payload_kg", _check("payload_kg", self.payload_kg, 0.0, MAX_PAYLOAD_KG, "kg"))
        object.__setattr__(self, "friction", _check("friction", self.friction, 0.0, MAX_FRICTION, "", lo_open=True))
        if not isinstance(self.gait, str) or self.gait not in GAITS:
            raise ValueError(f"scenario gait {self.gait!r} is unknown; valid: {', '.join(GAITS)}")

    @property
    def slope_rad(self) -> float:
        return math.radians(self.slope_deg)

    @property
    def duty_factor(self) -> float:
        return GAITS[self.gait]

    @property
    def label(self) -> str:
        """A short human-readable name, e.g. ``slope=+30° payload=0 kg friction=2 ripple``."""
        return f"slope={self.slope_deg:+g}° payload={self.payload_kg:g} kg friction={self.friction:g} {self.gait}"
