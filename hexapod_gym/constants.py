"""Every physical and numerical constant of the model, each with its source.

The paper (Burkus et al., *Machines* 2022, 10, 466) fixes some values (its Table 1 and Table 2); the
rest are the project's assumptions, each marked *assumed*, or a datasheet's values.  Nothing in the
simulation loop uses a number that is not defined here.  All values are SI.

Override any of them by building a new frozen instance, for example::

    from dataclasses import replace
    c = replace(DEFAULT_CONSTANTS, motor=replace(DEFAULT_CONSTANTS.motor, resistance_ohm=3.9))
    simulate(morphology, scenario, constants=c)
"""

from __future__ import annotations

import hashlib
import math
from dataclasses import asdict, dataclass, field

__all__ = [
    "MotorConstants",
    "BatteryConstants",
    "FrictionConstants",
    "DriveConstants",
    "MassConstants",
    "GeometryConstants",
    "JointLimits",
    "WalkingConstants",
    "SimulationConstants",
    "PhysicalConstants",
    "DEFAULT_CONSTANTS",
    "GRAVITY",
]

#: Standard gravity [m/s²] (ISO 80000-3).
GRAVITY = 9.80665


def _check(obj, *, positive=(), nonnegative=(), fraction=(), choices=None) -> None:
    """The physical sense of a constants dataclass's values: each named field (a number, or each element of a
    tuple) finite and > 0 (``positive``), ≥ 0 (``nonnegative``) or in (0, 1] (``fraction``); ``choices``: name →
    valid strings.  A one-line ``ValueError`` naming the class, the field and the valid range."""
    cls = type(obj).__name__
    for names, ok, text in ((positive, lambda v: v > 0, "> 0"), (nonnegative, lambda v: v >= 0, "≥ 0"),
                            (fraction, lambda v: 0 < v <= 1, "in (0, 1]")):
        for name in names:
            value = getattr(obj, name)
            for v in value if isinstance(value, tuple) else (value,):
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v) or not ok(v):
                    raise ValueError(f"{cls}.{name} = {value!r} must be a finite number {text}")
    for name, valid in (choices or {}).items():
        if getattr(obj, name) not in valid:
            raise ValueError(f"{cls}.{name} = {getattr(obj, name)!r} is unknown; valid: {', '.join(map(repr, valid))}")


@dataclass(frozen=True)
class MotorConstants:
    """One motor-reductor unit; all 24 are identical (paper Table 1: one combination).

    Faulhaber 2232U012SR class motor with a Faulhaber 26A class reductor.  The electrical constants
    are typical of that series and are *assumed* until measured values are available.
    """

    #: Torque constant Kt [N·m/A] (assumed, typical of the 2232U012SR series).
    torque_constant: float = 0.0138
    #: Back-EMF constant Ke [V·s/rad]; equal to Kt in SI for a DC motor.
    backemf_constant: float = 0.0138
    #: Terminal resistance R [Ω] (assumed, typical of the series).
    resistance_ohm: float = 4.1
    #: Rotor inertia [kg·m²] (assumed, typical of the series).
    rotor_inertia: float = 2.5e-7
    #: Nominal voltage [V] (paper Table 1: 12 V motor "012").
    nominal_voltage: float = 12.0
    #: Rated (continuous) motor torque [N·m] (paper Table 1: 10 mN·m).
    rated_torque: float = 0.010
    #: Reduction ratio of the reductor (Faulhaber 26A class, 134:1).
    gear_ratio: float = 134.0
    #: Efficiency η of the planetary gearhead [-]: the output receives η of the motor's torque, so a motor
    #: current ``i`` gives ``N·η·Kt·i`` at the unit output (Faulhaber's gearhead FAQ: "increase the torque
    #: requirement by the appropriate amount and make the calculations as if the gearhead were 100 %
    #: efficient").  1.0 = no gearhead loss beyond the validated joint friction (FrictionConstants).
    gearhead_efficiency: float = 1.0
    # Inductance is not modelled: its electrical time constant L/R ≈ 33 µs is negligible at the
    # 0.5 ms step.  ``nominal_voltage`` and ``rated_torque`` are recorded for reference (the drives are limited
    # by the battery voltage, not by a torque limit).

    def __post_init__(self) -> None:
        _check(self, positive=("torque_constant", "backemf_constant", "resistance_ohm", "rotor_inertia",
                               "nominal_voltage", "rated_torque", "gear_ratio"), fraction=("gearhead_efficiency",))

    @property
    def output_torque_constant(self) -> float:
        """Motor-shaft torque that reaches the gear train per ampere, ``η·Kt`` [N·m/A]: MuJoCo's dcmotor
        torque constant; the armature current of a recorded actuator force ``τ`` is ``τ / (η·Kt)``."""
        return self.torque_constant * self.gearhead_efficiency

    @property
    def reflected_inertia(self) -> float:
        """Rotor inertia seen at the unit output, ``J·N²`` [kg·m²] (the armature of the joint/tendon)."""
        return self.rotor_inertia * self.gear_ratio**2



@dataclass(frozen=True)
class BatteryConstants:
    """The battery model: an ideal source behind an internal resistance (paper §3, Table 2)."""

    #: Open-circuit voltage [V] (paper Table 2).
    open_circuit_voltage: float = 12.0
    #: Internal resistance [Ω] (paper Table 2).
    internal_resistance_ohm: float = 0.2
    #: Stored energy [J] (paper §2: 14.8 V, 5000 mAh LiPo = 266.4 kJ).
    stored_energy_j: float = 266_400.0

    def __post_init__(self) -> None:
        _check(self, positive=("open_circuit_voltage", "stored_energy_j"), nonnegative=("internal_resistance_ohm",))


@dataclass(frozen=True)
class FrictionConstants:
    """Joint friction of each motor-reductor unit, applied at the unit output (paper Table 2)."""

    #: Coulomb friction [N·m] (paper Table 2, validated on Szabad(ka)-II, ref. [19]).
    coulomb: float = 0.5
    #: Viscous friction [N·m·s/rad] (paper Table 2).
    viscous: float = 0.25
    #: Stribeck friction [N·m] (paper Table 2: 0, so not modelled; recorded for reference).
    stribeck: float = 0.0
    #: Foot-ground Coulomb friction coefficient of the default scenario: a non-slip contact.  The paper sets
    #: μ = 1 (Table 2, dry rubber on concrete) *and* assumes that the feet do not slip (§4.4: "the phenomenon of
    #: slippage is not considered"; §6: "a non-slip foot contact").  In this model the position-controlled legs
    #: load their stance feet with tangential/normal force ratios of 0.65–0.95 (median) on ±30° and ≈ 1 on
    #: 40° (measured, initial structure), so μ = 1 lets them slide (40° uphill: 58 % of the commanded distance);
    #: μ = 2 keeps them below the cone (``benchmarks/paper_conventions.py``).  ``Scenario(friction=1.0)`` is the
    #: paper's Coulomb value, for sliding studies.
    foot_ground: float = 2.0
    #: The paper's Coulomb coefficient (Table 2): dry rubber on concrete.
    paper_coulomb: float = 1.0
    #: Torsional and rolling friction of the contact [m] (MuJoCo's defaults, 0.005 and 0.0001; assumed: the
    #: small rubber contact patch of a spherical foot).
    torsional: float = 0.005
    #: Rolling friction of the contact [m] (MuJoCo's default 0.0001; assumed, as the torsional one).
    rolling: float = 0.0001
    #: Ground contact (time constant [s], damping ratio) (assumed: concrete is far stiffer than the foot
    #: spring; MuJoCo asks for a time constant of at least two time steps for stable contacts).
    ground_solref: tuple[float, float] = (0.004, 1.0)

    def __post_init__(self) -> None:
        _check(self, positive=("foot_ground", "paper_coulomb", "ground_solref"),
               nonnegative=("coulomb", "viscous", "stribeck", "torsional", "rolling"))


@dataclass(frozen=True)
class DriveConstants:
    """Differential gear drive and the motor position controller (paper §2–§3).

    The controller is a voltage-mode PD on the *motor* angle, ``v = Kp·e − Kd·ω``, clamped to the
    battery voltage.  It runs inside MuJoCo's ``dcmotor`` actuator at the physics rate; the
    equivalent torque-space gains are ``kp = Kp·K/R`` and ``kd = (Kd + K)·K/R``.
    One gain set serves every morphology.
    """

    #: Differential gear coefficient g: motor-unit output angles m = g·[[1, 1], [1, −1]]·[swing, lift]
    #: (reproduces paper Table 1: two 1.0 N·m units give 1.5 N·m at the differential joint).
    differential_coefficient: float = 0.75
    #: Proportional gain Kp [V/rad of motor angle].  Assumed (the paper gives no gains): 3 V/rad is a
    #: joint stiffness of Kp·K/R·N² = 181 N·m/rad per unit, so the 0.5 N·m Coulomb friction of a unit
    #: costs 0.16° of tracking error, and 1.7° of error saturates a drive at 12 V.  One value for all
    #: morphologies, not tuned per design.
    kp_volt_per_rad: float = 3.0
    #: Derivative gain Kd [V·s/rad of motor angle].  Assumed: with the back-EMF damping K²/R it gives a
    #: damping ratio of about 0.6 for a unit driving an initial-structure leg (about 0.4 without it).
    kd_volt_s_per_rad: float = 0.01
    #: Integral gain Ki [V/(rad·s)].  Zero: a PD drive; the paper names a PID but gives no gains.
    ki_volt_per_rad_s: float = 0.0

    def __post_init__(self) -> None:
        _check(self, positive=("differential_coefficient",),
               nonnegative=("kp_volt_per_rad", "kd_volt_s_per_rad", "ki_volt_per_rad_s"))


@dataclass(frozen=True)
class MassConstants:
    """Masses of the robot's parts (assumed; paper Table 2 for the electronics).

    Reference total with the initial structure: 0.40 + 2.0 + 6·(0.10 + 0.25 + 0.20·0.16 + 0.12
    + 0.30·0.12 + 0.02) = 5.748 kg.
    """

    #: Body shell at the reference width [kg] (assumed).
    body_shell: float = 0.40
    #: Reference body width for ``body_shell`` [m] (width of the initial structure).
    body_reference_width: float = 0.14
    #: Electronics and battery box [kg] (paper Table 2, fixed).
    electronics: float = 2.0
    #: 4th-DOF (body-module) unit, on the body at each attachment point [kg] (assumed).
    body_module_unit: float = 0.10
    #: Differential joint housing with its two motor units, at the hip [kg] (assumed).
    differential_unit: float = 0.25
    #: Knee motor unit, at the femur end [kg] (assumed).
    knee_unit: float = 0.12
    #: Femur tube, per metre of femur length [kg/m] (assumed).
    femur_per_m: float = 0.20
    #: Tibia with its spring-damper, per metre of tibia length [kg/m] (assumed).
    tibia_per_m: float = 0.30
    #: Spherical foot [kg] (assumed).
    foot: float = 0.02

    def __post_init__(self) -> None:
        _check(self, positive=("body_shell", "body_reference_width", "electronics", "body_module_unit",
                               "differential_unit", "knee_unit", "femur_per_m", "tibia_per_m", "foot"))


@dataclass(frozen=True)
class GeometryConstants:
    """Fixed geometry (paper Tables 1–2)."""

    #: Body shell length [m] (paper Table 1: robot length 400 mm).
    body_length: float = 0.40
    #: X distance between the outer pairs of coxa joints [m] (paper Table 2, fixed: 320 mm).
    leg_span_x: float = 0.32
    #: Body shell height [m] (assumed).
    body_height_shell: float = 0.05
    #: Body shell width margin beyond the widest pair of attachment points [m].
    body_width_margin: float = 0.04
    #: Electronics box size (x, y, z) [m] (paper Table 2: 100 × 50 × 50 mm).
    electronics_size: tuple[float, float, float] = (0.10, 0.05, 0.05)
    #: Payload box footprint (x, y) and height [m] on top of the body (assumed: a compact block).
    payload_size: tuple[float, float, float] = (0.10, 0.10, 0.04)
    #: Foot sphere radius [m].
    foot_radius: float = 0.015
    #: Foot spring-damper travel, each way [m] (±0.01 m).
    foot_travel: float = 0.01
    #: Visual/collision radius of the femur tube [m] (assumed; 3D-printed PLA/Al tubes).
    segment_radius: float = 0.008
    #: Tibia tube radius as a fraction of ``segment_radius`` (assumed: the lighter, thinner distal segment).
    tibia_radius_ratio: float = 0.8
    #: Body-module unit geom: a cylinder (radius, half-length) [m].  Assumed: the size of a 20 mm gearmotor
    #: housing; with the unit's mass (MassConstants) it sets the unit's moments of inertia.
    body_module_geom: tuple[float, float] = (0.018, 0.012)
    #: Differential-drive housing: a sphere radius [m] (assumed: it encloses two 20 mm gearmotors).
    differential_radius: float = 0.02
    #: Knee unit housing: a sphere radius [m] (assumed: one 20 mm gearmotor and its reducer).
    knee_unit_radius: float = 0.016

    def __post_init__(self) -> None:
        _check(self, positive=("body_length", "leg_span_x", "body_height_shell", "electronics_size", "payload_size",
                               "foot_radius", "foot_travel", "segment_radius", "tibia_radius_ratio",
                               "body_module_geom", "differential_radius", "knee_unit_radius"),
               nonnegative=("body_width_margin",))


@dataclass(frozen=True)
class JointLimits:
    """Working ranges of the leg joints used by the inverse kinematics [rad].

    Assumed (the paper gives none): wide enough that the initial structure and the whole search box
    of the paper can walk (paper §3: the limits were chosen so the IK "could implement all planned leg
    motions"), narrow enough to exclude poses the differential joint cannot take.  A target outside
    them is clamped and counted as an IK failure (the dexterity objective, Eq. 5).
    """

    #: Swing about the leg's vertical axis [rad], ±60°; + moves the foot forward.
    swing: tuple[float, float] = (-1.0472, 1.0472)
    #: Lift of the femur about the leg's horizontal axis [rad], −45° … +90°; + raises the femur.
    lift: tuple[float, float] = (-0.7854, 1.5708)
    #: Knee (femur–tibia) angle [rad], 10° … 160°; 0 = tibia in line with the femur, + bends the tibia down.
    knee: tuple[float, float] = (0.1745, 2.7925)
    #: The 4th DOF (body-module joint) about the body's lateral axis [rad], ±45°.
    body_module: tuple[float, float] = (-0.7854, 0.7854)

    def __post_init__(self) -> None:
        for name in ("swing", "lift", "knee", "body_module"):
            low, high = getattr(self, name)
            if not (math.isfinite(low) and math.isfinite(high) and low < high):
                raise ValueError(f"JointLimits.{name} = {(low, high)!r} must be finite with low < high [rad]")


@dataclass(frozen=True)
class WalkingConstants:
    """Readings of the walking algorithm that the paper leaves open (§3, §4.2, Table 6, Fig. 5).

    Each is a named convention; ``benchmarks/paper_conventions.py`` evaluates the paper's own structures
    under every reading, and the documentation's conventions page records which one the evidence supports.
    """

    #: Vertical profile of a swing over its phase s ∈ [0, 1]: ``"cosine"``, z = h·(1 − cos 2πs)/2 (zero
    #: vertical speed at lift-off and touch-down), or ``"sine"``, z = h·sin πs (the foot leaves and meets the
    #: ground at ±πh/T_swing, the touch-down the paper's foot spring-damper is there to absorb, §2).
    swing_profile: str = "sine"
    #: Height reference of each foot trajectory: ``"ground"``, every foot on one plane z = −body_height
    #: below the body centre, or ``"hip"``, each foot body_height below its own coxa (the middle feet move
    #: with ``inner_coxa_z_offset``).
    foot_height_reference: str = "ground"
    #: Reference of the trajectory Y offsets: ``"centre"``, measured from the body's centre line, or
    #: ``"hip"``, measured outward from the leg's own coxa.
    y_offset_reference: str = "hip"
    #: What a positive outer trajectory X offset does: ``"away"``, front feet forward and rear feet backward
    #: (away from the centre), or ``"forward"``, both outer pairs forward.
    outer_x_offset: str = "away"

    def __post_init__(self) -> None:
        for name, valid in (("swing_profile", ("cosine", "sine")), ("foot_height_reference", ("ground", "hip")),
                            ("y_offset_reference", ("centre", "hip")), ("outer_x_offset", ("away", "forward"))):
            if getattr(self, name) not in valid:
                raise ValueError(f"WalkingConstants.{name} = {getattr(self, name)!r} is unknown; valid: "
                                 f"{', '.join(map(repr, valid))}")


@dataclass(frozen=True)
class SimulationConstants:
    """Integration and protocol settings."""

    #: Physics step [s].  Chosen by convergence (``benchmarks/timestep_convergence.py``: 24 designs, the Eq. 13
    #: fitness against a 0.125 ms step): a 1 ms step is not converged for stiff, heavily damped feet (the
    #: paper's optimised 19.6 kN/m, 319 N·s/m on a 20 g foot: the foot hops at ≈ 31 Hz on flat ground, unloaded
    #: in 16 % of mid-stance samples, and slides 1.5 mm per stance; gone at 0.5 ms and below), deviating by
    #: 0.55 in median and up to 1.65, which an optimiser exploits; 0.5 ms deviates by 0.059 in median (90 % of
    #: designs within 0.26) for 1.5× the cost; 0.25 ms by 0.008 for 2.7×.
    timestep: float = 0.0005
    #: Walking algorithm, IK and output sample rate [Hz] (paper §3).
    control_rate_hz: float = 100.0
    #: Gait cycle period [s], one value for all morphologies (paper §4.4: "the highest speed at which
    #: the robot can follow the trajectory of the foot without any error").  The fastest period on a 50 ms grid
    #: at which the initial structure follows its foot trajectory on all three optimisation scenarios (flat,
    #: ±30°): no IK failure, no drive at its voltage limit for more than 1 % of the window, feet off the ground
    #: for ≥ 95 % of the planned swing samples, RMS foot-position error ≤ 2.5 mm (5 % of its step height).
    #: ``benchmarks/choose_cycle_period.py`` reproduces the sweep (at the 0.5 ms step: 1.00 s, a drive
    #: saturated 6 % of the window on 30° uphill; 1.05 s, an RMS foot error of 2.51 mm on 30° downhill; 1.10 s
    #: meets every bound).
    cycle_period_s: float = 1.10
    #: Settling time at the nominal pose before the warm-up cycle [s].  Measured (initial structure, flat
    #: and ±30°): after 0.25 s the body moves at 0.5–0.7 mm/s and the measured objectives agree with a
    #: 0.5 s settle to four digits.
    settle_s: float = 0.25
    #: Gait cycles run before measuring.
    warmup_cycles: int = 1
    #: Measured gait cycles (default).
    measured_cycles: int = 3
    #: MuJoCo integrator: implicit in velocity, so the stiff, heavily damped feet stay stable.  ``"discrete"``
    #: (MuJoCo ≥ 4.2) is the cheaper levels' integrator (``hexapod_gym.fidelity``).
    integrator: str = "implicitfast"
    #: Friction cone.  Elliptic is Coulomb's circular cone; MuJoCo's default pyramidal approximation
    #: with its soft constraints lets a standing robot creep down a 30° slope at 52 mm/s (measured).
    friction_cone: str = "elliptic"
    #: Ratio of frictional to normal constraint impedance (MuJoCo ``impratio``).  MuJoCo's friction
    #: constraints are soft, so a loaded foot creeps even inside the friction cone; a large impratio
    #: makes friction nearly hard, MuJoCo's documented remedy against slip.  Measured, the initial
    #: structure standing on 30° (``tests/test_simulation.py``) creeps 23 mm/s with impratio 1, 2.3 mm/s
    #: with 10, 0.49 mm/s with 50.  50 rather than higher: 100 creeps 0.25 mm/s but needs a third more
    #: Newton iterations (3.4 against 2.6 per step walking on flat ground; one 3-scenario set 15 % slower, 1 ms step)
    #: and walks the same within 0.5 % of the commanded distance.
    impratio: float = 50.0
    #: Iterations of MuJoCo's no-slip post-processing (0 = off).  It removes the remaining creep
    #: (0.013 mm/s standing on 30° with impratio 10 and 3 iterations) but switches MuJoCo to its dual
    #: constraint projection, which costs ≈ 30 % of every step whatever the iteration count (measured with a
    #: 1 ms physics step: one 3-scenario set 0.74 s with it, 0.56 s with impratio 50 and none), for walking that
    #: differs by < 1 % of the commanded distance and a mid-stance foot slip of the same size (Uphill30 median 1.9 mm
    #: either way).  Real sliding (beyond μ·N) is unaffected by either.
    noslip_iterations: int = 0
    #: Constraint solver iterations (MuJoCo default 100; Newton converges here in 1–3, so 50 is a cap).
    solver_iterations: int = 50
    #: Constraint Jacobian storage: sparse measured faster than dense for this 36-DOF robot (one 3-scenario
    #: set 0.56 s against 0.74 s, with a 1 ms physics step).
    jacobian: str = "sparse"
    #: Tilt of the body from its slope-aligned nominal orientation that counts as a fall [rad].
    fall_tilt_rad: float = 0.7853981633974483  # 45°

    def __post_init__(self) -> None:
        steps = 1.0 / (self.control_rate_hz * self.timestep)
        if not (self.timestep > 0 and self.control_rate_hz > 0) or abs(steps - round(steps)) > 1e-9 or round(steps) < 1:
            raise ValueError(f"the control period 1/control_rate_hz = {1 / self.control_rate_hz:g} s must be a whole "
                             f"number of timesteps ({self.timestep:g} s)")
        settle = self.settle_s * self.control_rate_hz
        if self.settle_s < 0 or abs(settle - round(settle)) > 1e-9:
            raise ValueError(f"settle_s = {self.settle_s:g} s must be a whole number of control periods "
                             f"({1 / self.control_rate_hz:g} s) ≥ 0")
        if self.warmup_cycles < 0 or self.measured_cycles < 1:
            raise ValueError("warmup_cycles must be ≥ 0 and measured_cycles ≥ 1")
        _check(self, positive=("cycle_period_s", "impratio", "solver_iterations", "fall_tilt_rad"),
               nonnegative=("noslip_iterations",),
               choices={"integrator": ("Euler", "RK4", "implicit", "implicitfast", "discrete"),
                        "friction_cone": ("pyramidal", "elliptic"), "jacobian": ("dense", "sparse", "auto")})

    @property
    def substeps(self) -> int:
        """Physics steps per control period."""
        n = round(1.0 / (self.control_rate_hz * self.timestep))
        return int(n)

    @property
    def control_dt(self) -> float:
        return self.substeps * self.timestep


@dataclass(frozen=True)
class PhysicalConstants:
    """All constants of the model in one object (hashable, so it can key caches)."""

    motor: MotorConstants = field(default_factory=MotorConstants)
    battery: BatteryConstants = field(default_factory=BatteryConstants)
    friction: FrictionConstants = field(default_factory=FrictionConstants)
    drive: DriveConstants = field(default_factory=DriveConstants)
    masses: MassConstants = field(default_factory=MassConstants)
    geometry: GeometryConstants = field(default_factory=GeometryConstants)
    joint_limits: JointLimits = field(default_factory=JointLimits)
    walking: WalkingConstants = field(default_factory=WalkingConstants)
    simulation: SimulationConstants = field(default_factory=SimulationConstants)

    def fingerprint(self) -> str:
        """A short stable digest of every value (used in cache keys and run metadata)."""
        text = repr(sorted(_flatten(asdict(self)).items()))
        return hashlib.sha256(text.encode()).hexdigest()[:16]


def _flatten(d: dict, prefix: str = "") -> dict:
    out = {}
    for k, v in d.items():
        key = f"{prefix}{k}"
        if isinstance(v, dict):
            out.update(_flatten(v, key + "."))
        else:
            out[key] = v
    return out


DEFAULT_CONSTANTS = PhysicalConstants()
