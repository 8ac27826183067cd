"""Does the robot do what its walking algorithm asks?  The checks of the paper's premises (§4.4, §6).

The paper walks "at the highest speed at which the robot can follow the trajectory of the foot without any
error" on "a non-slip foot contact".  These functions measure both on a simulation:

* :func:`saturated_fraction` — how often a drive sits at its voltage limit (the trajectory is deformed);
* :func:`liftoff_fraction` — how much of the planned swing the foot really spends off the ground;
* :func:`foot_tracking_error` — the foot-position error of the actual joint angles against the commanded;
* :func:`stance_slip` — how far each stance foot slides over the middle 60 % of its stance.

Sliding is the motion of the contact point, not of the foot sphere's centre: a sphere that rolls without
sliding moves its centre by ``r·Δθ``.  On a slope the leg's swing axis is aligned with gravity, not with the
ground normal (paper §4.4), so a stance foot rolls as the leg sweeps; :func:`stance_slip` reports both.
"""

from __future__ import annotations

from dataclasses import dataclass

import mujoco
import numpy as np

from . import objectives
from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .kinematics import leg_fk
from .layout import LEG_NAMES, leg_layout
from .morphology import Morphology
from .scenario import Scenario
from .simulation import Simulation
from .trace import Trace

__all__ = ["saturated_fraction", "liftoff_fraction", "foot_tracking_error", "StanceSlip", "stance_slip",
           "MAX_SATURATED", "MIN_LIFTOFF"]

#: The premises a design reported as optimal must hold on every optimisation scenario (the paper's robot follows
#: its foot trajectory, §4.4): no drive at its voltage limit for more than this fraction of the window, and the
#: feet off the ground for at least ``MIN_LIFTOFF`` of the planned swing.  Looser than the cycle-period rule's 1 %
#: and 95 % for the initial structure (``benchmarks/choose_cycle_period.py``), which fixes the period itself; an
#: optimised design may lower its step (the paper's own steps are 11–13 mm) and lift a little less.
MAX_SATURATED = 0.05
MIN_LIFTOFF = 0.90


def saturated_fraction(trace: Trace) -> float:
    """Fraction of the measured window's samples in which at least one drive reached its voltage limit."""
    return objectives.saturated_fraction(trace.saturated[trace.window])


def liftoff_fraction(trace: Trace) -> float:
    """Fraction of the window's planned swing samples (all legs) with the foot off the ground (touch = 0)."""
    w = trace.window
    return objectives.liftoff_fraction(trace.foot_force[w], trace.stance[w])


def foot_tracking_error(trace: Trace) -> float:
    """RMS over the window and the legs of ``|foot(actual angles) − foot(commanded angles)|`` [m], leg frame."""
    lay = leg_layout(trace.morphology, trace.constants)
    w = trace.window

    def foot(angles):
        return leg_fk(angles[..., 1], angles[..., 2], angles[..., 3], lay.femur_length[None], lay.tibia_length[None],
                      lay.side[None])

    e = np.linalg.norm(foot(trace.actual_angles[w]) - foot(trace.desired_angles[w]), axis=-1)
    return float(np.sqrt(np.mean(e**2)))


@dataclass(frozen=True)
class StanceSlip:
    """Per stance of the measured window (all legs): how far the foot moved over its middle 60 % [m]."""

    contact: np.ndarray  #: the contact point: ∫ (v + ω × (−r·n)) dt, tangential part (sliding)
    centre: np.ndarray  #: the sphere's centre (sliding and rolling)
    trace: Trace

    @property
    def median_contact(self) -> float:
        return float(np.median(self.contact))

    @property
    def median_centre(self) -> float:
        return float(np.median(self.centre))


def stance_slip(morphology=None, scenario: Scenario = Scenario(), *, constants: PhysicalConstants = DEFAULT_CONSTANTS,
                cycle_period_s: float | None = None, measured_cycles: int | None = None) -> StanceSlip:
    """Simulate and measure each stance foot's slide (see the module docstring).

    The contact point's velocity is sampled after every control period (100 Hz) and integrated over the
    middle 60 % of each stance of the measured window (touch-down and lift-off excluded).
    """
    sim = Simulation(Morphology.coerce(morphology), scenario, constants=constants, cycle_period_s=cycle_period_s,
                     measured_cycles=measured_cycles)
    m, r, n = sim.model, constants.geometry.foot_radius, sim.robot.ground_normal
    bodies = [m.body(f"{leg}_foot").id for leg in LEG_NAMES]
    vel = np.zeros(6)
    slip_velocity, centres = [], []
    while not sim.done:
        sim.advance()
        row = []
        for b in bodies:
            mujoco.mj_objectVelocity(m, sim.data, mujoco.mjtObj.mjOBJ_BODY, b, vel, 0)  # world: (ω, v) at the centre
            v = vel[3:] + np.cross(vel[:3], -r * n)
            row.append(v - np.dot(v, n) * n)
        slip_velocity.append(row)
        centres.append(sim.data.xpos[bodies].copy())
    tr = sim.trace()
    slip_velocity, centres = np.array(slip_velocity), np.array(centres)
    contact, centre = [], []
    for leg in range(len(LEG_NAMES)):
        s = tr.stance[: tr.n_samples, leg].astype(int)
        bounds = np.r_[0, np.flatnonzero(np.diff(s)) + 1, len(s)]
        for a, b in zip(bounds[:-1], bounds[1:]):
            if s[a] and a >= tr.measure_start and b <= tr.measure_stop:
                cut = (b - a) // 5
                contact.append(np.linalg.norm(slip_velocity[a + cut:b - cut, leg].sum(axis=0) * tr.dt))
                centre.append(np.linalg.norm(centres[b - cut - 1, leg] - centres[a + cut, leg]))
    return StanceSlip(np.array(contact), np.array(centre), tr)
