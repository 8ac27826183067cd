"""The paper's objective functions (§4.1, Eq. 2–10) as pure functions of arrays, and their trace adapter.

Every function takes plain arrays of the *measured window* and returns a number; nothing
here simulates.  ``objectives_from_trace`` applies them to a :class:`~hexapod_gym.trace.Trace`.

Conventions:

* positions are in the *slope frame*: x along the walking direction on the ground, y lateral, z along
  the ground normal; Δx is the distance travelled along the slope;
* rotations are measured from the slope-aligned nominal body orientation, in degrees; f_r counts their
  fluctuation about the window's mean (a steady tilt is reported apart as ``attitude_offset``);
* the battery current is ``I_sum`` of the linear drivers (Σ|i_k|, or the PWM alternative), and
  ``U_bat·I_sum`` is integrated at the physics rate (0.5 ms) (``Trace.battery_power`` is its mean per 10 ms).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, fields

import numpy as np

from ._numerics import dot
from .constants import GRAVITY

__all__ = [
    "OBJECTIVE_NAMES",
    "MIN_DISPLACEMENT_M",
    "MIN_PROGRESS",
    "DEXTERITY_PENALTY",
    "energy_per_metre",
    "cost_of_transport",
    "dexterity",
    "translational_motion",
    "rotational_motion",
    "ROTATION_REFERENCES",
    "attitude_offset",
    "amplitude_spectrum",
    "vibration",
    "torque_differences",
    "saturated_fraction",
    "liftoff_fraction",
    "Objectives",
    "objectives_from_trace",
    "selected_units",
    "TORQUE_READINGS",
    "JOINT_READINGS",
    "DEFAULT_TORQUE_UNITS",
    "check_torque_units",
    "DEXTERITY_COUNTS",
    "dexterity_failures",
    "FLAGS",
    "FLAG_SEPARATOR",
    "flags_of",
    "qualified_flags",
    "flags_text",
]

#: The objectives of Eq. 11, by the names used in weights and tables.
OBJECTIVE_NAMES: tuple[str, ...] = ("energy", "mass", "dexterity", "translation", "rotation", "vibration", "torque")

#: Floor of the travelled distance in f_E and CoT [m]: a design that does not advance at least this far
#: (or walks backwards) is charged its energy per millimetre, so f_E is finite, never infinite.
MIN_DISPLACEMENT_M = 1e-3

#: Progress below which a completed run counts as not walking [-]: the distance travelled over the window
#: as a fraction of the distance the gait commands.  Assumed: a design that covers less than a quarter of
#: its commanded stride is not walking the scenario (it slides back, or its feet slip); it is flagged
#: ``no_progress`` and scored like a fall (``fitness.py``), so creeping is never rewarded over walking.
MIN_PROGRESS = 0.25

#: The dexterity penalty: f_d's value when every position of the window failed (paper Eq. 5: 10 per failure,
#: here graded by the fraction of (sample, leg) evaluations that failed).
DEXTERITY_PENALTY = 10.0


def energy_per_metre(power, dt: float, displacement: float, min_displacement: float = MIN_DISPLACEMENT_M) -> float:
    """f_E = E / Δx [J/m] (paper Eq. 2), ``E = Σ U_bat·I_sum·Δt``.

    ``power``: battery power samples ``U_bat·I_sum`` [W]; ``dt``: their spacing [s]; ``displacement``:
    Δx along the walking direction [m], floored at ``min_displacement`` (see ``MIN_DISPLACEMENT_M``).
    """
    energy = float(np.sum(power) * dt)
    return energy / max(float(displacement), min_displacement)


def cost_of_transport(power, dt: float, displacement: float, mass: float,
                      min_displacement: float = MIN_DISPLACEMENT_M) -> float:
    """CoT = E / (m·g·Δx) [-] (paper Eq. 3); same Δx floor as f_E."""
    return energy_per_metre(power, dt, displacement, min_displacement) / (mass * GRAVITY)


def dexterity(ik_failed, penalty: float = DEXTERITY_PENALTY) -> float:
    """f_d = penalty × fraction of the (sample, leg) evaluations that failed [-] (paper Eq. 5, graded).

    ``ik_failed``: (n, 6) bool, what counts as a failure is :func:`dexterity_failures`'s.  0 when every commanded
    foot position of the window was reached and followed; ``penalty`` when none was.  Not normalised in the fitness.
    """
    f = np.asarray(ik_failed, dtype=bool)
    return float(penalty * f.mean()) if f.size else 0.0


def _rms(x, axis=0):
    return np.sqrt(np.mean(np.square(x), axis=axis))


def translational_motion(time, position) -> float:
    """f_t = max(rms e_x, rms e_y, rms e_z) [m] (paper Eq. 6).

    ``position``: (n, 3) body positions in the slope frame.  ``e_x = x −`` its least-squares line over the
    window (the steady advance is wanted motion), ``e_y = y − y₀`` (y₀: first sample), ``e_z = z −`` its
    mean.
    """
    p = np.asarray(position, dtype=float)
    t = np.asarray(time, dtype=float)
    if len(p) < 2:
        return math.nan
    # the least-squares line in closed form (np.polyfit goes through LAPACK, whose bits depend on the CPU)
    tc = (t - t[0]) - np.add.reduce(t - t[0]) / len(t)
    xc = p[:, 0] - np.add.reduce(p[:, 0]) / len(p)
    ex = xc - dot(tc, xc) / dot(tc, tc) * tc
    ey = p[:, 1] - p[0, 1]
    ez = p[:, 2] - p[:, 2].mean()
    return float(max(_rms(ex), _rms(ey), _rms(ez)))


#: References of the rotational error e_α, e_β, e_γ in f_r (Eq. 7).
ROTATION_REFERENCES = ("mean", "nominal")


def rotational_motion(rpy_rad, reference: str = "mean") -> float:
    """f_r = max(rms e_roll, rms e_pitch, rms e_yaw) [deg] (paper Eq. 7).

    ``rpy_rad``: (n, 3) roll, pitch, yaw relative to the slope-aligned nominal orientation [rad].
    ``reference="mean"``: each angle's error is taken about its mean over the window, as ``e_z`` is in f_t —
    rotational *motion* ("a wobble or shake", paper §4.1), so a steady attitude scores 0 and is reported
    apart by :func:`attitude_offset`; a heading that drifts is motion and counts.  ``reference="nominal"``:
    the error is the angle itself, measured from the slope-aligned nominal orientation, so a steady tilt
    counts too.
    """
    a = np.asarray(rpy_rad, dtype=float)
    if len(a) == 0:
        return math.nan
    if reference == "mean":
        a = a - a.mean(axis=0)
    elif reference != "nominal":
        raise ValueError(f"rotation reference {reference!r} is unknown; "
                         f"valid: {', '.join(map(repr, ROTATION_REFERENCES))}")
    return float(np.degrees(_rms(a).max()))


def attitude_offset(rpy_rad) -> float:
    """Largest steady deviation from the nominal orientation: max over axes of |mean angle| [deg]."""
    a = np.asarray(rpy_rad, dtype=float)
    return float(np.degrees(np.abs(a.mean(axis=0)).max())) if len(a) else math.nan


def amplitude_spectrum(signal, dt: float) -> tuple[np.ndarray, np.ndarray]:
    """Single-sided amplitude spectrum of each column, DC removed: frequencies [Hz] and amplitudes.

    ``A(f_k) = 2·|X_k| / n`` for ``k = 1 … n//2`` (``X = rfft(x − mean x)``), so a sinusoid of amplitude a
    at a bin frequency has ``A = a``; the Nyquist bin of an even ``n`` has no mirror and is not doubled.
    """
    x = np.asarray(signal, dtype=float)
    x = x - x.mean(axis=0)
    n = len(x)
    spec = np.abs(np.fft.rfft(x, axis=0)) * 2.0 / n
    if n % 2 == 0:
        spec[-1] /= 2.0
    freq = np.fft.rfftfreq(n, dt)
    return freq[1:], spec[1:]


def vibration(acceleration, dt: float, kind: str = "peak") -> float:
    """f_v [m/s²] (paper Eq. 8 ``kind="peak"``, Eq. 9 ``kind="rms"``): the largest over the x, y, z axes of
    the peak or the RMS of the body's linear-acceleration amplitude spectrum (DC removed)."""
    a = np.asarray(acceleration, dtype=float)
    if len(a) < 2:
        return math.nan
    _, spec = amplitude_spectrum(a, dt)
    if kind == "peak":
        return float(spec.max())
    if kind == "rms":
        return float(_rms(spec).max())
    raise ValueError(f"vibration kind {kind!r} is unknown; valid: 'peak', 'rms'")


def saturated_fraction(saturated) -> float:
    """Fraction of the samples in which at least one drive reached its voltage limit [-]; ``saturated``: (n, 24)
    bool (``Trace.saturated``).  The premise of the paper's §4.4: a drive at its limit deforms the trajectory."""
    s = np.asarray(saturated, dtype=bool)
    return float(s.any(axis=1).mean()) if len(s) else math.nan


def liftoff_fraction(foot_force, stance) -> float:
    """Fraction of the planned swing samples (all legs) with the foot off the ground (touch force 0) [-];
    ``foot_force``, ``stance``: (n, 6).  A foot that drags through its swing does not follow its trajectory."""
    swing = ~np.asarray(stance, dtype=bool)
    return float((np.asarray(foot_force) <= 0)[swing].mean()) if swing.any() else math.nan


def torque_differences(rms_torques) -> float:
    """f_τ = population standard deviation of the units' RMS torques [N·m] (paper Eq. 10)."""
    r = np.asarray(rms_torques, dtype=float)
    return float(np.sqrt(np.mean((r - r.mean()) ** 2))) if r.size else math.nan


#: The readings of f_τ (Eq. 10): which torques the spread is taken over, and the paper's words for each.  The
#: paper's text is split: Eq. 10 reads "M_k is the torque measured at joint k" and Table 1 rates torques per
#: joint ("Joint 1, 2 … 1.5 N·m, 2.25 N·m; Joint 3 … 1.0, 1.5"), while §5.2 speaks of "the two motors of the
#: differential gear drive".  The default is chosen by the conventions study (see the documentation).
TORQUE_READINGS: dict[str, str] = {
    "joints": "the 12 torques of joints 1 and 2 (swing and lift) of the six legs, Gᵀ·[τ_A, τ_B] of each differential "
              "(Eq. 10: 'the torque measured at joint k'; Table 1 rates joints 1 and 2 together)",
    "leg_joints": "the 18 torques of joints 1–3 (swing, lift and knee) of the six legs (Eq. 10 with K = 18 joints)",
    "differential": "the output torques of the 12 motor units of the six differential drives (§5.2: 'the two motors "
                    "of the differential gear drive')",
    "leg": "the output torques of all 18 leg motor units (differential and knee)",
}
#: The readings taken at the joints (``electromechanics.joint_torque``) rather than at the motor units.
JOINT_READINGS = frozenset({"joints", "leg_joints"})
#: The default reading.
DEFAULT_TORQUE_UNITS = "joints"


def check_torque_units(torque_units: str) -> str:
    if torque_units not in TORQUE_READINGS:
        raise ValueError(f"torque_units {torque_units!r} is unknown; valid: {', '.join(map(repr, TORQUE_READINGS))}")
    return torque_units


def selected_units(torque_units: str) -> np.ndarray:
    """Indices (per leg: body module, swing or unit A, lift or unit B, knee; 4 per leg) of the torques that
    enter f_τ under ``torque_units`` (:data:`TORQUE_READINGS`).  The body-module torques are never included."""
    leg = np.arange(6)[:, None] * 4
    if check_torque_units(torque_units) in ("differential", "joints"):
        return (leg + np.array([1, 2])).ravel()
    return (leg + np.array([1, 2, 3])).ravel()


#: What the dexterity objective counts as a failed (sample, leg): ``"ik"``, a commanded foot position out of reach
#: (paper Eq. 5); ``"ik+saturation"`` (default), also a leg one of whose drives is at its voltage limit in that
#: control period, so its foot cannot follow the commanded trajectory (§4.4: the robot walks "at the highest speed
#: at which [it] can follow the trajectory of the foot without any error"; §5.2: positions it cannot follow are
#: penalised).  The clamp itself marks a failure; no tolerance is added.
DEXTERITY_COUNTS = ("ik+saturation", "ik")


def dexterity_failures(trace, counts: str = "ik+saturation") -> np.ndarray:
    """(n, 6) bool: the (sample, leg) pairs the dexterity objective counts as failed (:data:`DEXTERITY_COUNTS`)."""
    if counts == "ik":
        return np.asarray(trace.ik_failed, dtype=bool)
    if counts == "ik+saturation":
        return np.asarray(trace.ik_failed, dtype=bool) | trace.leg_saturated
    raise ValueError(f"dexterity_counts {counts!r} is unknown; valid: {', '.join(map(repr, DEXTERITY_COUNTS))}")


@dataclass(frozen=True)
class Objectives:
    """All objectives of one simulation's measured window (SI units; rotation in degrees)."""

    energy: float  #: f_E [J/m]
    cost_of_transport: float  #: CoT [-], with the total moving mass (robot and payload)
    mass: float  #: f_m [kg], the robot's own mass (paper Eq. 4; no payload)
    dexterity: float  #: f_d [-]
    translation: float  #: f_t [m]
    rotation: float  #: f_r [deg]
    attitude_offset: float  #: steady tilt from the nominal orientation [deg] (not an Eq. 11 objective)
    vibration: float  #: f_v [m/s²]
    torque: float  #: f_τ [N·m]
    displacement: float  #: Δx over the window [m]
    commanded_displacement: float  #: what the gait commands over the window [m]
    progress: float  #: Δx / commanded Δx [-]
    speed: float  #: mean speed along the walking direction [m/s]
    energy_j: float  #: E over the window [J]
    ik_failed: float  #: fraction of the window's (sample, leg) foot targets out of reach [-] (the IK part of f_d)
    saturated: float  #: fraction of the window with a drive at its voltage limit [-] (a premise, not an objective)
    liftoff: float  #: fraction of the planned swing with the foot off the ground [-] (a premise, not an objective)
    completed_fraction: float  #: recorded part of the planned measured window, 1 unless it fell
    fell: bool
    diverged: bool
    no_progress: bool  #: progress below ``min_progress``

    def as_dict(self) -> dict:
        return {f.name: getattr(self, f.name) for f in fields(self)}  # all scalars: no deep copy needed

    @property
    def flags(self) -> tuple[str, ...]:
        """What went wrong in this run, as flag words (see :data:`FLAGS`), in that order."""
        return flags_of(self)


#: The flag words of a run, in the order they are listed: ``fall`` (body on the ground or tilted past 45°),
#: ``diverged`` (the integration failed), ``ik_failure`` (a foot target out of reach), ``saturated`` (a drive at its
#: voltage limit: the foot does not follow its trajectory there), ``no_progress`` (a completed run that did not
#: walk).  Across a scenario set each word is qualified as ``"<scenario>:<word>"``; as text (history files, tables)
#: words are joined by :data:`FLAG_SEPARATOR`.
FLAGS: tuple[str, ...] = ("fall", "diverged", "ik_failure", "saturated", "no_progress")
FLAG_SEPARATOR = ";"


def flags_of(obj: Objectives) -> tuple[str, ...]:
    """The flag words of one run (:data:`FLAGS`)."""
    out = []
    if obj.fell:
        out.append("fall")
    if obj.diverged:
        out.append("diverged")
    if obj.ik_failed > 0:
        out.append("ik_failure")
    if obj.saturated > 0:
        out.append("saturated")
    if obj.no_progress:
        out.append("no_progress")
    return tuple(out)


def qualified_flags(scenario_name: str, flags) -> tuple[str, ...]:
    """One scenario's flag words as they appear across a scenario set: ``"<scenario>:<word>"``."""
    return tuple(f"{scenario_name}:{f}" for f in flags)


def flags_text(flags) -> str:
    """Flag words as one string (the history files' and tables' form)."""
    return FLAG_SEPARATOR.join(flags)


def objectives_from_trace(trace, *, dexterity_penalty: float = DEXTERITY_PENALTY, vibration_kind: str = "peak",
                          torque_units: str = DEFAULT_TORQUE_UNITS, min_displacement: float = MIN_DISPLACEMENT_M,
                          min_progress: float = MIN_PROGRESS, rotation_reference: str = "mean",
                          dexterity_counts: str = "ik+saturation") -> Objectives:
    """Evaluate every objective on the trace's measured window."""
    w = trace.window
    n_rec = max(trace.measure_stop - trace.measure_start, 0)
    n_plan = trace.planned_stop - trace.measure_start
    dt = trace.dt
    disp = trace.displacement() if n_rec > 0 else 0.0
    commanded = trace.commanded_speed * n_plan * dt
    progress = disp / commanded if commanded > 0 else 0.0
    power = trace.battery_power[w]
    torque_ms = trace.joint_torque_mean_square if torque_units in JOINT_READINGS else trace.unit_torque_mean_square
    rms = np.sqrt(torque_ms[w].mean(axis=0)) if n_rec else np.full(24, np.nan)
    return Objectives(
        energy=energy_per_metre(power, dt, disp, min_displacement),
        cost_of_transport=cost_of_transport(power, dt, disp, trace.total_mass, min_displacement),
        mass=trace.total_mass - trace.scenario.payload_kg,
        dexterity=dexterity(dexterity_failures(trace, dexterity_counts)[w], dexterity_penalty),
        translation=translational_motion(trace.time[w], trace.position_slope[w]),
        rotation=rotational_motion(trace.rpy[w], rotation_reference),
        attitude_offset=attitude_offset(trace.rpy[w]),
        vibration=vibration(trace.body_acceleration[w], dt, vibration_kind),
        torque=torque_differences(rms[selected_units(torque_units)]),
        displacement=disp,
        commanded_displacement=commanded,
        progress=progress,
        speed=trace.speed(),
        energy_j=float(np.sum(power) * dt),
        ik_failed=float(np.mean(trace.ik_failed[w])) if n_rec else 0.0,
        saturated=saturated_fraction(trace.saturated[w]),
        liftoff=liftoff_fraction(trace.foot_force[w], trace.stance[w]),
        completed_fraction=n_rec / n_plan if n_plan > 0 else 0.0,
        fell=trace.fell,
        diverged=trace.diverged,
        no_progress=progress < min_progress,
    )
