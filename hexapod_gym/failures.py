"""When a run ends early: the fall and divergence rules of a simulation, in one place.

A control period just simulated is judged from its end state (qpos, qvel), its last sensordata, MuJoCo's
warning counters of the period and its clock:

* **diverged** (the period is dropped: it is not a sample of this robot): MuJoCo warned while stepping (it
  answers a bad qpos/qvel/qacc by resetting the data, a full contact or constraint arena by dropping
  them), or its clock fell behind the period's end (a reset restarts it), or the state stopped being finite;
* **fall_contact**: the body touched the ground (its contact sensor) — with ``stop_on_fall``;
* **fall_tilt**: the body's z axis is more than ``fall_tilt_rad`` (45°) from the ground normal — with
  ``stop_on_fall``.

:class:`FailureRules` judges one simulation; the stepping (``stepper.PeriodStepper``) applies each
simulation's own rules after each period, alone or in a batch.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass

import mujoco
import numpy as np

from .constants import PhysicalConstants

__all__ = ["WARNINGS", "FailureRules", "tilt_cosine"]

#: MuJoCo's warnings while stepping (VGEOMFULL belongs to rendering).  Any of them ends a run as diverged; the
#: first three come with MuJoCo's own reset of the data, the last two with a full contact/constraint arena.
WARNINGS = ("BADQACC", "BADQVEL", "BADQPOS", "BADCTRL", "INERTIA", "CONTACTFULL", "CNSTRFULL")
#: index of each of them in MuJoCo's warning table (``MjData.warning``)
WARNING_INDEX = np.array([int(getattr(mujoco.mjtWarning, f"mjWARN_{nm}")) for nm in WARNINGS])

# where the finiteness probe reads the state row (qpos, qvel): body height, forward and yaw velocity (a NaN
# or inf anywhere in the state reaches these within a step)
_PROBE_Z, _PROBE_VX, _PROBE_WZ = 2, 0, 5  # qpos[2]; qvel[0], qvel[5]


def tilt_cosine(qw, qx, qy, qz, n0, n1, n2):
    """The cosine of the body's tilt: its z axis (from its orientation quaternion ``(qw, qx, qy, qz)``) dotted
    with the ground normal ``(n0, n1, n2)``, world frame.  Floats, or arrays over a batch (same bits); the fall
    rule compares it with ``cos(fall_tilt_rad)``."""
    return (2 * (qx * qz + qw * qy)) * n0 + (2 * (qy * qz - qw * qx)) * n1 + (1 - 2 * (qx * qx + qy * qy)) * n2


def warning_message(seen: Sequence[str]) -> str:
    """The ``error`` text of a run that MuJoCo's warnings ``seen`` (names of ``WARNINGS``) ended."""
    if set(seen) & {"BADQACC", "BADQVEL", "BADQPOS"}:
        return "MuJoCo found the state unstable (bad qpos/qvel/qacc) and reset it"
    if set(seen) & {"CONTACTFULL", "CNSTRFULL"}:
        return "MuJoCo dropped contacts or constraints (arena full)"
    return f"MuJoCo warned {', '.join(seen)} while stepping"


_NOT_FINITE = "the state stopped being finite or MuJoCo's clock fell behind the period"


@dataclass(frozen=True)
class FailureRules:
    """The rules of one simulation: its model's ``nq``, its ground normal (world frame) and body-contact
    sensor address, whether a fall ends the run, and the protocol's timing."""

    nq: int
    ground_normal: tuple[float, float, float]
    body_contact_sensor: int
    stop_on_fall: bool
    control_dt: float
    half_step: float
    cos_fall: float

    @classmethod
    def of(cls, nq: int, ground_normal, body_contact_sensor: int, constants: PhysicalConstants,
           stop_on_fall: bool) -> FailureRules:
        s = constants.simulation
        n = np.asarray(ground_normal, dtype=float)
        return cls(nq=int(nq), ground_normal=(float(n[0]), float(n[1]), float(n[2])),
                   body_contact_sensor=int(body_contact_sensor), stop_on_fall=bool(stop_on_fall),
                   control_dt=s.control_dt, half_step=s.timestep / 2, cos_fall=math.cos(s.fall_tilt_rad))

    def judge(self, time: float, periods: int, state: np.ndarray, sensors: np.ndarray,
              warnings: Sequence) -> tuple[str, str, bool]:
        """``(termination, error, drop)`` of the period that ended at MuJoCo time ``time`` after ``periods``
        periods, with end ``state`` (qpos, qvel), last ``sensors`` (sensordata) and MuJoCo's warning stats of
        the period (``warnings``: one per ``WARNINGS``, with ``.number``).  ``("", "", False)``: go on;
        ``drop``: the period is not a sample of this robot (a divergence)."""
        for w in warnings:
            if w.number:
                seen = [nm for nm, v in zip(WARNINGS, warnings) if v.number]
                return "diverged", warning_message(seen), True
        nq = self.nq
        if time < periods * self.control_dt - self.half_step or not math.isfinite(
                state[_PROBE_Z] + state[nq + _PROBE_VX] + state[nq + _PROBE_WZ]):
            return "diverged", _NOT_FINITE, True
        if not self.stop_on_fall:
            return "", "", False
        if sensors[self.body_contact_sensor] > 0:
            return "fall_contact", "", False
        n = self.ground_normal
        if tilt_cosine(*state[3:7].tolist(), n[0], n[1], n[2]) < self.cos_fall:
            return "fall_tilt", "", False
        return "", "", False
