# A design study of hexapod-gym (docs/study.md): the robot's constants, the search space, the scenario
# set and the evaluation.  Written by `hexapod-gym study init`: the paper's study (Burkus et al.,
# Machines 2022), each value commented with its source.  A value may carry a unit ("95 mm",
# "19.6 kN/m", {value: 95, unit: mm}); a bare number is the SI unit written here.  Delete what you do
# not change: an absent key is the paper's value.
name: "paper"
description: "the paper's robot, search space and scenario set"

constants:
  # One motor-reductor unit; all 24 are identical (paper Table 1: one combination).
  motor:
    # Torque constant Kt [N·m/A] (assumed, typical of the 2232U012SR series).
    torque_constant: 0.0138 N·m/A
    # Back-EMF constant Ke [V·s/rad]; equal to Kt in SI for a DC motor.
    backemf_constant: 0.0138 V·s/rad
    # Terminal resistance R [Ω] (assumed, typical of the series).
    resistance_ohm: 4.1 Ω
    # Rotor inertia [kg·m²] (assumed, typical of the series).
    rotor_inertia: 2.5e-07 kg·m²
    # Nominal voltage [V] (paper Table 1: 12 V motor "012").
    nominal_voltage: 12.0 V
    # Rated (continuous) motor torque [N·m] (paper Table 1: 10 mN·m).
    rated_torque: 0.01 N·m
    # Reduction ratio of the reductor (Faulhaber 26A class, 134:1).
    gear_ratio: 134.0
    # Efficiency η of the planetary gearhead [-]: the output receives η of the motor's torque, so a
    # motor current ``i`` gives ``N·η·Kt·i`` at the unit output (Faulhaber's gearhead FAQ: "increase
    # the torque requirement by the appropriate amount and make the calculations as if the gearhead
    # were 100 % efficient").  1.0 = no gearhead loss beyond the validated joint friction
    # (FrictionConstants).
    gearhead_efficiency: 1.0
  # The battery model: an ideal source behind an internal resistance (paper §3, Table 2).
  battery:
    # Open-circuit voltage [V] (paper Table 2).
    open_circuit_voltage: 12.0 V
    # Internal resistance [Ω] (paper Table 2).
    internal_resistance_ohm: 0.2 Ω
    # Stored energy [J] (paper §2: 14.8 V, 5000 mAh LiPo = 266.4 kJ).
    stored_energy_j: 266400.0 J
  # Joint friction of each motor-reductor unit, applied at the unit output (paper Table 2).
  friction:
    # Coulomb friction [N·m] (paper Table 2, validated on Szabad(ka)-II, ref. [19]).
    coulomb: 0.5 N·m
    # Viscous friction [N·m·s/rad] (paper Table 2).
    viscous: 0.25 N·m·s/rad
    # Stribeck friction [N·m] (paper Table 2: 0, so not modelled; recorded for reference).
    stribeck: 0.0 N·m
    # Foot-ground Coulomb friction coefficient of the default scenario: a non-slip contact.  The
    # paper sets μ = 1 (Table 2, dry rubber on concrete) *and* assumes that the feet do not slip
    # (§4.4: "the phenomenon of slippage is not considered"; §6: "a non-slip foot contact").  In
    # this model the position-controlled legs load their stance feet with tangential/normal force
    # ratios of 0.65–0.95 (median) on ±30° and ≈ 1 on 40° (measured, initial structure), so μ = 1
    # lets them slide (40° uphill: 47 % of the commanded distance); μ = 2 keeps them below the cone
    # (``benchmarks/paper_conventions.py``).  ``Scenario(friction=1.0)`` is the paper's Coulomb
    # value, for sliding studies.
    foot_ground: 2.0
    # The paper's Coulomb coefficient (Table 2): dry rubber on concrete.
    paper_coulomb: 1.0
    # Torsional and rolling friction of the contact [m] (MuJoCo's defaults, 0.005 and 0.0001;
    # assumed: the small rubber contact patch of a spherical foot).
    torsional: 0.005 m
    # Rolling friction of the contact [m] (MuJoCo's default 0.0001; assumed, as the torsional one).
    rolling: 0.0001 m
    # Ground contact (time constant [s], damping ratio) (assumed: concrete is far stiffer than the
    # foot spring; MuJoCo asks for a time constant of at least two time steps for stable contacts).
    ground_solref: [0.004 s, 1.0]
  # Differential gear drive and the motor position controller (paper §2–§3).
  drive:
    # Differential gear coefficient g: motor-unit output angles m = g·[[1, 1], [1, −1]]·[swing,
    # lift] (reproduces paper Table 1: two 1.0 N·m units give 1.5 N·m at the differential joint).
    differential_coefficient: 0.75
    # Proportional gain Kp [V/rad of motor angle].  Assumed (the paper gives no gains): 3 V/rad is a
    # joint stiffness of Kp·K/R·N² = 181 N·m/rad per unit, so the 0.5 N·m Coulomb friction of a unit
    # costs 0.16° of tracking error, and 1.7° of error saturates a drive at 12 V.  One value for all
    # morphologies, not tuned per design.
    kp_volt_per_rad: 3.0 V/rad
    # Derivative gain Kd [V·s/rad of motor angle].  Assumed: with the back-EMF damping K²/R it gives
    # a damping ratio of about 0.6 for a unit driving an initial-structure leg (about 0.4 without
    # it).
    kd_volt_s_per_rad: 0.01 V·s/rad
    # Integral gain Ki [V/(rad·s)].  Zero: a PD drive; the paper names a PID but gives no gains.
    ki_volt_per_rad_s: 0.0 V/(rad·s)
  # Masses of the robot's parts (assumed; paper Table 2 for the electronics).
  masses:
    # Body shell at the reference width [kg] (assumed).
    body_shell: 0.4 kg
    # Reference body width for ``body_shell`` [m] (width of the initial structure).
    body_reference_width: 0.14 m
    # Electronics and battery box [kg] (paper Table 2, fixed).
    electronics: 2.0 kg
    # 4th-DOF (body-module) unit, on the body at each attachment point [kg] (assumed).
    body_module_unit: 0.1 kg
    # Differential joint housing with its two motor units, at the hip [kg] (assumed).
    differential_unit: 0.25 kg
    # Knee motor unit, at the femur end [kg] (assumed).
    knee_unit: 0.12 kg
    # Femur tube, per metre of femur length [kg/m] (assumed).
    femur_per_m: 0.2 kg/m
    # Tibia with its spring-damper, per metre of tibia length [kg/m] (assumed).
    tibia_per_m: 0.3 kg/m
    # Spherical foot [kg] (assumed).
    foot: 0.02 kg
  # Fixed geometry (paper Tables 1–2).
  geometry:
    # Body shell length [m] (paper Table 1: robot length 400 mm).
    body_length: 0.4 m
    # X distance between the outer pairs of coxa joints [m] (paper Table 2, fixed: 320 mm).
    leg_span_x: 0.32 m
    # Body shell height [m] (assumed).
    body_height_shell: 0.05 m
    # Body shell width margin beyond the widest pair of attachment points [m].
    body_width_margin: 0.04 m
    # Electronics box size (x, y, z) [m] (paper Table 2: 100 × 50 × 50 mm).
    electronics_size: [0.1 m, 0.05 m, 0.05 m]
    # Payload box footprint (x, y) and height [m] on top of the body (assumed: a compact block).
    payload_size: [0.1 m, 0.1 m, 0.04 m]
    # Foot sphere radius [m].
    foot_radius: 0.015 m
    # Foot spring-damper travel, each way [m] (±0.01 m).
    foot_travel: 0.01 m
    # Visual/collision radius of the femur tube [m] (assumed; 3D-printed PLA/Al tubes).
    segment_radius: 0.008 m
    # Tibia tube radius as a fraction of ``segment_radius`` (assumed: the lighter, thinner distal
    # segment).
    tibia_radius_ratio: 0.8
    # Body-module unit geom: a cylinder (radius, half-length) [m].  Assumed: the size of a 20 mm
    # gearmotor housing; with the unit's mass (MassConstants) it sets the unit's moments of inertia.
    body_module_geom: [0.018 m, 0.012 m]
    # Differential-drive housing: a sphere radius [m] (assumed: it encloses two 20 mm gearmotors).
    differential_radius: 0.02 m
    # Knee unit housing: a sphere radius [m] (assumed: one 20 mm gearmotor and its reducer).
    knee_unit_radius: 0.016 m
  # Working ranges of the leg joints used by the inverse kinematics [rad].
  joint_limits:
    # Swing about the leg's vertical axis [rad], ±60°; + moves the foot forward.
    swing: [-1.0472 rad, 1.0472 rad]
    # Lift of the femur about the leg's horizontal axis [rad], −45° … +90°; + raises the femur.
    lift: [-0.7854 rad, 1.5708 rad]
    # Knee (femur–tibia) angle [rad], 10° … 160°; 0 = tibia in line with the femur, + bends the
    # tibia down.
    knee: [0.1745 rad, 2.7925 rad]
    # The 4th DOF (body-module joint) about the body's lateral axis [rad], ±45°.
    body_module: [-0.7854 rad, 0.7854 rad]
  # Readings of the walking algorithm that the paper leaves open (§3, §4.2, Table 6, Fig. 5).
  walking:
    # Vertical profile of a swing over its phase s ∈ [0, 1]: ``"cosine"``, z = h·(1 − cos 2πs)/2
    # (zero vertical speed at lift-off and touch-down), or ``"sine"``, z = h·sin πs (the foot leaves
    # and meets the ground at ±πh/T_swing, the touch-down the paper's foot spring-damper is there to
    # absorb, §2).
    swing_profile: "sine"
    # Height reference of each foot trajectory: ``"ground"``, every foot on one plane z =
    # −body_height below the body centre, or ``"hip"``, each foot body_height below its own coxa
    # (the middle feet move with ``inner_coxa_z_offset``).
    foot_height_reference: "ground"
    # Reference of the trajectory Y offsets: ``"centre"``, measured from the body's centre line, or
    # ``"hip"``, measured outward from the leg's own coxa.
    y_offset_reference: "hip"
    # What a positive outer trajectory X offset does: ``"away"``, front feet forward and rear feet
    # backward (away from the centre), or ``"forward"``, both outer pairs forward.
    outer_x_offset: "away"
  # Integration and protocol settings.
  simulation:
    # Physics step [s].  Chosen by convergence (``benchmarks/timestep_convergence.py``: 23 designs,
    # the Eq. 13 fitness against a 0.125 ms step): a 1 ms step is not converged for stiff, heavily
    # damped feet (the paper's optimised 19.6 kN/m, 319 N·s/m on a 20 g foot: the foot hops at ≈ 31
    # Hz on flat ground, unloaded in 17 % of mid-stance samples, and slides 1.4 mm per stance; gone
    # at 0.5 ms and below), deviating by 0.23 in median and up to 0.63, which an optimiser exploits;
    # 0.5 ms deviates by 0.023 in median (90 % of designs within 0.12) for 1.5× the cost; 0.25 ms by
    # 0.006 for 2.7×.
    timestep: 0.0005 s
    # Walking algorithm, IK and output sample rate [Hz] (paper §3).
    control_rate_hz: 100.0 Hz
    # Gait cycle period [s], one value for all morphologies (paper §4.4: "the highest speed at which
    # the robot can follow the trajectory of the foot without any error").  The fastest period on a
    # 50 ms grid at which the initial structure follows its foot trajectory on all three
    # optimisation scenarios (flat, ±30°): no IK failure, no drive at its voltage limit for more
    # than 1 % of the window, feet off the ground for ≥ 95 % of the planned swing samples, RMS foot-
    # position error ≤ 2.5 mm (5 % of its step height). ``benchmarks/choose_cycle_period.py``
    # reproduces the sweep (at the 0.5 ms step: 1.00 s, a drive saturated 6 % of the window on 30°
    # uphill; 1.05 s, an RMS foot error of 2.51 mm on 30° downhill; 1.10 s meets every bound).
    cycle_period_s: 1.1 s
    # Settling time at the nominal pose before the warm-up cycle [s].  Measured (initial structure,
    # flat and ±30°): after 0.25 s the body moves at 0.5–0.7 mm/s and the measured objectives agree
    # with a 0.5 s settle to four digits.
    settle_s: 0.25 s
    # Gait cycles run before measuring.
    warmup_cycles: 1
    # Measured gait cycles (default).
    measured_cycles: 3
    # MuJoCo integrator: implicit in velocity, so the stiff, heavily damped feet stay stable.
    integrator: "implicitfast"
    # Friction cone.  Elliptic is Coulomb's circular cone; MuJoCo's default pyramidal approximation
    # with its soft constraints lets a standing robot creep down a 30° slope at 52 mm/s (measured).
    friction_cone: "elliptic"
    # Ratio of frictional to normal constraint impedance (MuJoCo ``impratio``).  MuJoCo's friction
    # constraints are soft, so a loaded foot creeps even inside the friction cone; a large impratio
    # makes friction nearly hard, MuJoCo's documented remedy against slip.  Measured, the initial
    # structure standing on 30° (``tests/test_simulation.py``) creeps 23 mm/s with impratio 1, 2.3
    # mm/s with 10, 0.49 mm/s with 50.  50 rather than higher: 100 creeps 0.25 mm/s but needs a
    # third more Newton iterations (3.4 against 2.6 per step walking on flat ground; one 3-scenario
    # set 15 % slower) and walks the same within 0.5 % of the commanded distance.
    impratio: 50.0
    # Iterations of MuJoCo's no-slip post-processing (0 = off).  It removes the remaining creep
    # (0.013 mm/s standing on 30° with impratio 10 and 3 iterations) but switches MuJoCo to its dual
    # constraint projection, which costs ≈ 30 % of every step whatever the iteration count
    # (measured: one 3-scenario set 0.74 s with it, 0.56 s with impratio 50 and none), for walking
    # that differs by < 1 % of the commanded distance and a mid-stance foot slip of the same size
    # (Uphill30 median 1.9 mm either way).  Real sliding (beyond μ·N) is unaffected by either.
    noslip_iterations: 0
    # Constraint solver iterations (MuJoCo default 100; Newton converges here in 1–3, so 50 is a
    # cap).
    solver_iterations: 50
    # Constraint Jacobian storage: sparse measured faster than dense for this 36-DOF robot (one
    # 3-scenario set 0.56 s against 0.74 s).
    jacobian: "sparse"
    # Tilt of the body from its slope-aligned nominal orientation that counts as a fall [rad].
    fall_tilt_rad: 0.7853981633974483 rad

# The 19 parameters (paper Table 2, converted to SI): a free one has its starting value and search
# limits {start, lower, upper}; write {fixed: VALUE} to hold one at a value.  The starting design is
# also the design the fitness is normalised by (paper Eq. 12: the initial structure).
search:
  # Y distance between legs within the outer pairs (structural; paper Table 2: initial value, lower
  # and upper limit).
  outer_leg_y_distance: {start: 0.1 m, lower: 0.06 m, upper: 0.14 m}
  # Y distance between legs within the inner pair (structural; paper Table 2: initial value, lower
  # and upper limit).
  inner_leg_y_distance: {start: 0.1 m, lower: 0.06 m, upper: 0.14 m}
  # Inner coxa X position (offset) (structural; paper Table 2: initial value, lower and upper
  # limit).
  inner_coxa_x_offset: {start: 0.0 m, lower: -0.04 m, upper: 0.04 m}
  # Inner coxa Z position (offset) (structural; paper Table 2: initial value, lower and upper
  # limit).
  inner_coxa_z_offset: {start: 0.0 m, lower: -0.005 m, upper: 0.005 m}
  # Outer femur length (structural; paper Table 2: initial value, lower and upper limit).
  outer_femur_length: {start: 0.16 m, lower: 0.14 m, upper: 0.18 m}
  # Inner femur length (structural; paper Table 2: initial value, lower and upper limit).
  inner_femur_length: {start: 0.16 m, lower: 0.16 m, upper: 0.18 m}
  # Outer tibia length (structural; paper Table 2: initial value, lower and upper limit).
  outer_tibia_length: {start: 0.12 m, lower: 0.12 m, upper: 0.16 m}
  # Inner tibia length (structural; paper Table 2: initial value, lower and upper limit).
  inner_tibia_length: {start: 0.12 m, lower: 0.12 m, upper: 0.16 m}
  # Electronics center of gravity X position (offset) (structural; paper Table 2: initial value,
  # lower and upper limit).
  electronics_cog_x_offset: {start: 0.0 m, lower: -0.05 m, upper: 0.05 m}
  # Electronics center of gravity Z position (offset) (structural; paper Table 2: initial value,
  # lower and upper limit).
  electronics_cog_z_offset: {start: 0.0 m, lower: -0.05 m, upper: 0.05 m}
  # Feet spring constant (spring_damper; paper Table 2: initial value, lower and upper limit).
  foot_spring_stiffness: {start: 10000.0 N/m, lower: 15000.0 N/m, upper: 20000.0 N/m}
  # Feet damping coefficient (spring_damper; paper Table 2: initial value, lower and upper limit).
  foot_damping: {start: 100.0 N·s/m, lower: 50.0 N·s/m, upper: 500.0 N·s/m}
  # Body height (Z) (walking; paper Table 2: initial value, lower and upper limit).
  body_height: {start: 0.12 m, lower: 0.07 m, upper: 0.12 m}
  # Trajectory height (Z) (walking; paper Table 2: initial value, lower and upper limit).
  trajectory_height: {start: 0.05 m, lower: 0.01 m, upper: 0.1 m}
  # Trajectory length (X) (walking; paper Table 2: initial value, lower and upper limit).
  trajectory_length: {start: 0.04 m, lower: 0.045 m, upper: 0.05 m}
  # Outer leg trajectory offset in X direction (walking; paper Table 2: initial value, lower and
  # upper limit).
  outer_trajectory_x_offset: {start: 0.0 m, lower: -0.04 m, upper: 0.04 m}
  # Inner leg trajectory offset in X direction (walking; paper Table 2: initial value, lower and
  # upper limit).
  inner_trajectory_x_offset: {start: 0.0 m, lower: -0.04 m, upper: 0.04 m}
  # Outer leg trajectory offset in Y direction (walking; paper Table 2: initial value, lower and
  # upper limit).
  outer_trajectory_y_offset: {start: 0.16 m, lower: 0.12 m, upper: 0.14 m}
  # Inner leg trajectory offset in Y direction (walking; paper Table 2: initial value, lower and
  # upper limit).
  inner_trajectory_y_offset: {start: 0.16 m, lower: 0.12 m, upper: 0.2 m}

# The paper's optimisation set, Eq. 13: 2·flat + Uphill30 + Downhill30.
# A catalogue scenario by name (`hexapod-gym scenarios`), or {slope_deg, payload_kg, friction, gait,
# weight}; a scenario without friction stands on constants.friction.foot_ground.
scenarios:
  - {name: flat, weight: 2.0}
  - {name: uphill30, weight: 1.0}
  - {name: downhill30, weight: 1.0}

# The evaluation settings (hexapod_gym.fitness.EvaluationSettings) but the constants (above).
evaluation:
  # Measured gait cycles per evaluation (None: the constants' protocol,
  # SimulationConstants.measured_cycles).
  measured_cycles: null
  # Gait cycle period [s] (None: the constants' SimulationConstants.cycle_period_s).
  cycle_period_s: null
  # Battery current model: "linear" (I_sum = Σ|i|, the paper's Eq. 4 reading) or "pwm".
  driver: "linear"
  # Which torques f_τ spreads over (objectives.TORQUE_READINGS): "joints" (the 12 swing and lift
  # joint torques, paper Eq. 10 and Table 1), "leg_joints" (with the knees), "differential" (the 12
  # differential motor units, §5.2) or "leg" (all 18 leg units).
  torque_units: "joints"
  # What f_d counts as a failed position (objectives.DEXTERITY_COUNTS): "ik+saturation" (out of
  # reach, or a drive of the leg at its voltage limit: the foot cannot follow its trajectory, paper
  # §4.4) or "ik" (Eq. 5 alone).
  dexterity_counts: "ik+saturation"
  # Vibration objective: "peak" (paper Eq. 8) or "rms" (Eq. 9).
  vibration_kind: "peak"
  # f_r about the measured window's "mean" orientation or the slope-aligned "nominal" one
  # (objectives).
  rotation_reference: "mean"
  # Dexterity penalty per IK failure (paper Eq. 5: 10).
  dexterity_penalty: 10.0
  # Score of a failed run per scenario, at least this and at most twice it (hexapod_gym.fitness's
  # docstring).
  fall_penalty: 10.0
  # Displacement floor of the energy objective [m] (objectives.MIN_DISPLACEMENT_M).
  min_displacement: 0.001 m
  # Least progress, a fraction of the commanded distance, that counts as walking
  # (objectives.MIN_PROGRESS).
  min_progress: 0.25
  # Objective weights w_o (paper Eq. 11; default Eq. 12: energy, dexterity, rotation, torque, each
  # 1).
  weights: {dexterity: 1.0, energy: 1.0, rotation: 1.0, torque: 1.0}
