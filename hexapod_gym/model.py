"""Build the MuJoCo model of one morphology on one scenario with ``mujoco.MjSpec``.

The topology is the same for every morphology (so models can be batched later): a floating body
with the electronics box, the payload box and the six 4th-DOF units; per leg a body-module joint
(4th DOF, about the body's lateral axis), the swing and lift joints of the differential (one point,
coxa length 0), the knee, and a passive prismatic foot spring-damper ending in a spherical foot.

Electromechanics (paper §3, Table 1–2): 24 identical motor-reductor units, each a MuJoCo
``dcmotor`` actuator (gear 134 to its unit output, on-board PD position controller whose voltage is
clamped to the battery voltage).  The body-module and knee units drive their joint; the two units of
a differential drive fixed tendons ``A = g·(swing + lift)`` and ``B = g·(swing − lift)``, so the joint
torques are ``Gᵀ·[τA, τB]``.  Each unit's output carries its reflected rotor inertia (armature) and the
paper's Coulomb and viscous friction: on the joint for body-module and knee units, on the tendon for
the differential units.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from .constants import GRAVITY, PhysicalConstants
from .layout import LEG_NAMES, LegLayout, leg_layout
from .morphology import Morphology
from .scenario import Scenario

__all__ = ["RobotModel", "build_model", "build_spec", "dcmotor_gains", "UNIT_KINDS", "differential_matrix"]

#: The four motor-reductor units of each leg, in actuator order.
UNIT_KINDS: tuple[str, ...] = ("body_module", "diff_a", "diff_b", "knee")

# Collision classes: the ground collides with the robot; the robot does not collide with itself.
_GROUND_TYPE, _GROUND_AFFINITY = 1, 2
_ROBOT_TYPE, _ROBOT_AFFINITY = 2, 0


def differential_matrix(g: float) -> np.ndarray:
    """``G`` with motor-unit output angles ``[mA, mB] = G·[swing, lift]``."""
    return g * np.array([[1.0, 1.0], [1.0, -1.0]])


@dataclass(frozen=True)
class RobotModel:
    """A compiled model and the indices the simulation needs."""

    model: mujoco.MjModel
    morphology: Morphology
    scenario: Scenario
    constants: PhysicalConstants
    layout: LegLayout
    #: qpos / qvel addresses, (6,) each, legs in LEG_NAMES order.
    qpos_body_module: np.ndarray
    qpos_swing: np.ndarray
    qpos_lift: np.ndarray
    qpos_knee: np.ndarray
    qpos_foot: np.ndarray
    qvel_joints: np.ndarray  #: (6, 4): body_module, swing, lift, knee
    #: Actuator index of each unit, (6, 4) in UNIT_KINDS order.
    actuator: np.ndarray
    #: Sensor addresses.
    sensor_foot_touch: np.ndarray
    sensor_body_contact: int
    #: First address of the 24 actuator-force and of the 24 actuator-velocity sensors (actuator order).
    sensor_actuator_force: int
    sensor_actuator_velocity: int
    torso_body: int
    #: Nominal torso pose at the start (world frame): position and quaternion (w, x, y, z).
    torso_pos0: np.ndarray
    torso_quat0: np.ndarray
    #: Unit vector of the walking direction along the slope, and the ground normal (world frame).
    walk_dir: np.ndarray
    ground_normal: np.ndarray
    #: The slope frame's axes in the world frame, as the columns of a rotation (walking direction, lateral,
    #: ground normal): the rotation of ``torso_quat0``.
    slope_rotation: np.ndarray

    @property
    def total_mass(self) -> float:
        """Total mass of the robot with its payload [kg] (paper Eq. 4 plus the payload)."""
        return float(self.model.body_subtreemass[self.torso_body])



def _pitch_quat(slope_rad: float) -> np.ndarray:
    """Quaternion (w, x, y, z) of a rotation about +y by −slope: tilts +x up for an uphill slope."""
    half = -slope_rad / 2
    return np.array([math.cos(half), 0.0, math.sin(half), 0.0])


def dcmotor_gains(c: PhysicalConstants) -> tuple[float, float, float]:
    """Torque-space (kp, ki, kd) of MuJoCo's dcmotor for the voltage-mode PD of ``DriveConstants``.

    The drive applies ``v = Kp·e + Ki·∫e − Kd·ω`` (motor side), clamped to ±U_bat, to a motor with
    ``τ = K/R·(v − K·ω)`` (``τ``: the torque that reaches the gear train, ``η·Kt·i``; here ``K/R`` stands for
    ``η·Kt/R`` and the back-EMF ``K·ω`` for ``Ke·ω``).  MuJoCo's dcmotor computes ``τ = kp·e + ki·∫e − kd·ω``
    and clamps it to ``K/R·(±Vmax − K·ω)`` — the same clamp.  So ``kp = Kp·K/R``, ``ki = Ki·K/R`` and
    ``kd = (Kd + K)·K/R`` make the two identical (checked in ``tests/test_electromechanics.py``).
    """
    m, d = c.motor, c.drive
    k_over_r = m.output_torque_constant / m.resistance_ohm
    return (d.kp_volt_per_rad * k_over_r, d.ki_volt_per_rad_s * k_over_r,
            (d.kd_volt_s_per_rad + m.backemf_constant) * k_over_r)


def _dcmotor(act: mujoco.MjsActuator, c: PhysicalConstants) -> None:
    m = c.motor
    kp, ki, kd = dcmotor_gains(c)
    act.set_to_dcmotor(
        motorconst=[m.output_torque_constant, m.backemf_constant],
        resistance=m.resistance_ohm,
        controller=[kp, ki, kd, 0.0, 0.0, c.battery.open_circuit_voltage],
        ctrlspec=int(mujoco.mjtCtrlInput.mjINPUT_POS),
    )
    act.gear = [m.gear_ratio, 0, 0, 0, 0, 0]


def build_spec(morphology: Morphology, scenario: Scenario,
               constants: PhysicalConstants) -> tuple[mujoco.MjSpec, LegLayout]:
    """The robot on its scenario's ground as an ``MjSpec`` (not compiled), and the legs' layout.

    Built in named parts, in this order (the order fixes the compiled model's element indices): solver
    options, visuals, the ground, the body, each leg with its drives, the sensors, the camera.
    """
    lay = leg_layout(morphology, constants)
    spec = mujoco.MjSpec()
    spec.modelname = "szabadka3"
    _solver_options(spec, constants)
    _visuals(spec)
    ground_q = _ground(spec, scenario, constants)
    pos0 = _torso_start(ground_q, morphology.body_height)
    torso = _body(spec, morphology, scenario, lay, constants, pos0, ground_q)
    for i, leg in enumerate(LEG_NAMES):
        _leg(torso, i, leg, morphology, scenario, lay, constants)
        _leg_drives(spec, leg, constants)
    _sensors(spec)
    # World-aligned camera following the robot's centre of mass (the world's subtree COM), so a slope
    # shows as a slope.
    spec.worldbody.add_camera(name="track", mode=mujoco.mjtCamLight.mjCAMLIGHT_TRACKCOM,
                              pos=(pos0 + [0.6, -0.9, 0.45]).tolist(), xyaxes=[0.83, 0.55, 0, -0.2, 0.3, 0.93])
    return spec, lay


#: Contact filters of the robot's colliding geoms and of its drawn-only geoms (no mass, or mass without contact).
_ROBOT = dict(contype=_ROBOT_TYPE, conaffinity=_ROBOT_AFFINITY)
_VISUAL = dict(contype=0, conaffinity=0)


def _solver_options(spec: mujoco.MjSpec, c: PhysicalConstants) -> None:
    """Integrator, constraint solver and gravity (``SimulationConstants``)."""
    sim = c.simulation
    spec.option.timestep = sim.timestep
    spec.option.integrator = getattr(mujoco.mjtIntegrator, f"mjINT_{sim.integrator.upper()}")
    spec.option.iterations = sim.solver_iterations
    spec.option.cone = getattr(mujoco.mjtCone, f"mjCONE_{sim.friction_cone.upper()}")
    spec.option.impratio = sim.impratio
    spec.option.noslip_iterations = sim.noslip_iterations
    spec.option.jacobian = getattr(mujoco.mjtJacobian, f"mjJAC_{sim.jacobian.upper()}")
    spec.option.gravity = [0.0, 0.0, -GRAVITY]
    spec.compiler.degree = False


def _visuals(spec: mujoco.MjSpec) -> None:
    """Offscreen buffer, shadows and the textures (nothing here changes the physics)."""
    spec.visual.global_.offwidth = 1920
    spec.visual.global_.offheight = 1080
    spec.visual.map.shadowclip = 0.3  # a tight shadow frustum: no shadow-map specks on the far ground
    tex = spec.add_texture(name="grid", type=mujoco.mjtTexture.mjTEXTURE_2D,
                           builtin=mujoco.mjtBuiltin.mjBUILTIN_CHECKER, width=64, height=64,
                           rgb1=[0.55, 0.57, 0.6], rgb2=[0.42, 0.44, 0.47])
    spec.add_texture(name="sky", type=mujoco.mjtTexture.mjTEXTURE_SKYBOX, builtin=mujoco.mjtBuiltin.mjBUILTIN_GRADIENT,
                     width=32, height=32, rgb1=[0.55, 0.7, 0.9], rgb2=[0.95, 0.97, 1.0])
    mat = spec.add_material(name="ground")
    mat.textures[int(mujoco.mjtTextureRole.mjTEXROLE_RGB)] = tex.name
    mat.texrepeat = [20, 20]


def _ground(spec: mujoco.MjSpec, scenario: Scenario, c: PhysicalConstants) -> np.ndarray:
    """The light and the ground plane, pitched by the scenario's slope; returns the slope's quaternion."""
    fr = c.friction
    world = spec.worldbody
    world.add_light(name="sun", pos=[0, 0, 3], dir=[0, 0, -1], type=int(mujoco.mjtLightType.mjLIGHT_DIRECTIONAL))
    ground_q = _pitch_quat(scenario.slope_rad)
    world.add_geom(name="ground", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[10, 10, 0.1], quat=ground_q,
                   material="ground", friction=[scenario.friction, fr.torsional, fr.rolling], priority=1,
                   solref=list(fr.ground_solref), contype=_GROUND_TYPE, conaffinity=_GROUND_AFFINITY)
    return ground_q


def _body(spec: mujoco.MjSpec, morphology: Morphology, scenario: Scenario, lay: LegLayout, c: PhysicalConstants,
          pos0: np.ndarray, ground_q: np.ndarray) -> mujoco.MjsBody:
    """The torso on its free joint: shell, electronics, payload and the IMU site; returns it."""
    g, ms = c.geometry, c.masses
    torso = spec.worldbody.add_body(name="torso", pos=pos0.tolist(), quat=ground_q.tolist())
    torso.add_freejoint(name="root")
    shell_mass = ms.body_shell * lay.body_width / ms.body_reference_width
    torso.add_geom(name="shell", type=mujoco.mjtGeom.mjGEOM_BOX, mass=shell_mass,
                   size=[g.body_length / 2, lay.body_width / 2, g.body_height_shell / 2],
                   rgba=[0.85, 0.55, 0.15, 1], **_ROBOT)
    ex, ey, ez = g.electronics_size
    epos = [morphology.electronics_cog_x_offset, 0.0, morphology.electronics_cog_z_offset]
    torso.add_geom(name="electronics", type=mujoco.mjtGeom.mjGEOM_BOX, mass=ms.electronics,
                   size=[ex / 2, ey / 2, ez / 2], pos=epos, group=3, rgba=[0.15, 0.3, 0.7, 1], **_ROBOT)
    # what is drawn of it: 1 mm smaller, so faces flush with the shell's do not flicker (no mass, no contact)
    torso.add_geom(name="electronics_visual", type=mujoco.mjtGeom.mjGEOM_BOX, mass=0.0,
                   size=[ex / 2 - 1e-3, ey / 2 - 1e-3, ez / 2 - 1e-3], pos=epos, rgba=[0.15, 0.3, 0.7, 1], **_VISUAL)
    px, py, pz = g.payload_size
    torso.add_geom(name="payload", type=mujoco.mjtGeom.mjGEOM_BOX, mass=scenario.payload_kg,
                   size=[px / 2, py / 2, pz / 2], pos=[0.0, 0.0, g.body_height_shell / 2 + pz / 2],
                   rgba=[0.5, 0.5, 0.5, 1.0 if scenario.payload_kg > 0 else 0.0], **_ROBOT)
    torso.add_site(name="imu", pos=[0, 0, 0], size=[0.005, 0.005, 0.005])
    return torso


def _leg(torso: mujoco.MjsBody, i: int, leg: str, morphology: Morphology, scenario: Scenario, lay: LegLayout,
         c: PhysicalConstants) -> None:
    """Leg ``i``'s chain on the torso: body module (q4), femur on the differential's two hinges (ψ, α),
    tibia on the knee (β), and the foot on its spring-damper slide."""
    g, ms, fr = c.geometry, c.masses, c.friction
    armature = c.motor.reflected_inertia
    s = float(lay.side[i])
    lf, lt = float(lay.femur_length[i]), float(lay.tibia_length[i])
    attach = lay.attachment[i].tolist()
    torso.add_geom(name=f"{leg}_body_module_unit", type=mujoco.mjtGeom.mjGEOM_CYLINDER,
                   mass=ms.body_module_unit, size=[*g.body_module_geom, 0], pos=attach,
                   quat=[math.sqrt(0.5), math.sqrt(0.5), 0, 0], rgba=[0.2, 0.2, 0.2, 1], **_VISUAL)
    module = torso.add_body(name=f"{leg}_module", pos=attach)
    module.add_joint(name=f"{leg}_body_module", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 1, 0],
                     armature=armature, frictionloss=fr.coulomb, damping=fr.viscous)
    module.add_geom(name=f"{leg}_differential", type=mujoco.mjtGeom.mjGEOM_SPHERE,
                    size=[g.differential_radius, 0, 0], mass=ms.differential_unit, rgba=[0.3, 0.3, 0.3, 1],
                    **_VISUAL)

    femur = module.add_body(name=f"{leg}_femur")
    femur.add_joint(name=f"{leg}_swing", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, -s])
    femur.add_joint(name=f"{leg}_lift", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[s, 0, 0])
    femur.add_geom(name=f"{leg}_femur", type=mujoco.mjtGeom.mjGEOM_CAPSULE, size=[g.segment_radius, 0, 0],
                   fromto=[0, 0, 0, 0, s * lf, 0], mass=ms.femur_per_m * lf, rgba=[0.75, 0.75, 0.78, 1], **_ROBOT)
    femur.add_geom(name=f"{leg}_knee_unit", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[g.knee_unit_radius, 0, 0],
                   pos=[0, s * lf, 0], mass=ms.knee_unit, rgba=[0.3, 0.3, 0.3, 1], **_VISUAL)

    tibia = femur.add_body(name=f"{leg}_tibia", pos=[0, s * lf, 0])
    tibia.add_joint(name=f"{leg}_knee", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[-s, 0, 0],
                    armature=armature, frictionloss=fr.coulomb, damping=fr.viscous)
    tibia.add_geom(name=f"{leg}_tibia", type=mujoco.mjtGeom.mjGEOM_CAPSULE,
                   size=[g.segment_radius * g.tibia_radius_ratio, 0, 0],
                   fromto=[0, 0, 0, 0, s * max(lt - g.foot_radius - g.foot_travel, 1e-3), 0],
                   mass=ms.tibia_per_m * lt, rgba=[0.75, 0.75, 0.78, 1], **_ROBOT)

    foot = tibia.add_body(name=f"{leg}_foot", pos=[0, s * lt, 0])
    foot.add_joint(name=f"{leg}_foot_spring", type=mujoco.mjtJoint.mjJNT_SLIDE, axis=[0, s, 0],
                   stiffness=morphology.foot_spring_stiffness, damping=morphology.foot_damping,
                   range=[-g.foot_travel, g.foot_travel], limited=mujoco.mjtLimited.mjLIMITED_TRUE)
    foot.add_geom(name=f"{leg}_foot", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[g.foot_radius, 0, 0],
                  mass=ms.foot, friction=[scenario.friction, fr.torsional, fr.rolling], rgba=[0.1, 0.1, 0.1, 1],
                  **_ROBOT)
    foot.add_site(name=f"{leg}_foot_site", size=[g.foot_radius * 1.05, 0, 0])


def _leg_drives(spec: mujoco.MjSpec, leg: str, c: PhysicalConstants) -> None:
    """The leg's four drives: the differential's two motors act on tendons ``g·(ψ ± α)``, the body-module
    and knee motors on their joints; each a DC motor with its reducer and PID (``_dcmotor``)."""
    fr = c.friction
    gdiff = c.drive.differential_coefficient
    armature = c.motor.reflected_inertia
    for unit, sign in (("diff_a", 1.0), ("diff_b", -1.0)):
        ten = spec.add_tendon(name=f"{leg}_{unit}", armature=armature, frictionloss=fr.coulomb,
                              damping=[fr.viscous, 0.0, 0.0])
        ten.wrap_joint(f"{leg}_swing", gdiff)
        ten.wrap_joint(f"{leg}_lift", sign * gdiff)
    for unit in UNIT_KINDS:
        trn = mujoco.mjtTrn.mjTRN_TENDON if unit in ("diff_a", "diff_b") else mujoco.mjtTrn.mjTRN_JOINT
        _dcmotor(spec.add_actuator(name=f"{leg}_{unit}", target=f"{leg}_{unit}", trntype=trn), c)


def _sensors(spec: mujoco.MjSpec) -> None:
    """Foot touch, body-ground contact, and every actuator's force and velocity (in actuator order: one copy of
    sensordata per physics step records all the simulation needs at the physics rate)."""
    for leg in LEG_NAMES:
        spec.add_sensor(name=f"{leg}_touch", type=mujoco.mjtSensor.mjSENS_TOUCH, objtype=mujoco.mjtObj.mjOBJ_SITE,
                        objname=f"{leg}_foot_site")
    spec.add_sensor(name="body_contact", type=mujoco.mjtSensor.mjSENS_CONTACT, objtype=mujoco.mjtObj.mjOBJ_BODY,
                    objname="torso", reftype=mujoco.mjtObj.mjOBJ_GEOM, refname="ground", intprm=[1, 0, 1])
    for kind, stype in (("force", mujoco.mjtSensor.mjSENS_ACTUATORFRC),
                        ("velocity", mujoco.mjtSensor.mjSENS_ACTUATORVEL)):
        for leg in LEG_NAMES:
            for unit in UNIT_KINDS:
                spec.add_sensor(name=f"{leg}_{unit}_{kind}", type=stype, objtype=mujoco.mjtObj.mjOBJ_ACTUATOR,
                                objname=f"{leg}_{unit}")


def _rotation(quat: np.ndarray) -> np.ndarray:
    mat = np.zeros(9)
    mujoco.mju_quat2Mat(mat, np.asarray(quat, dtype=float))
    return mat.reshape(3, 3)


def _torso_start(ground_q: np.ndarray, body_height: float) -> np.ndarray:
    """Where the torso starts: ``body_height`` above the ground along its normal (world frame)."""
    return _rotation(ground_q)[:, 2] * body_height


def build_model(morphology: Morphology, scenario: Scenario, constants: PhysicalConstants) -> RobotModel:
    """Compile the model of ``morphology`` on ``scenario``."""
    spec, lay = build_spec(morphology, scenario, constants)
    model = spec.compile()

    def jq(name):
        return model.jnt_qposadr[model.joint(name).id]

    def jv(name):
        return model.jnt_dofadr[model.joint(name).id]

    qvel = np.array([[jv(f"{leg}_{j}") for j in ("body_module", "swing", "lift", "knee")] for leg in LEG_NAMES])
    actuator = np.array([[model.actuator(f"{leg}_{u}").id for u in UNIT_KINDS] for leg in LEG_NAMES])
    ground_q = _pitch_quat(scenario.slope_rad)
    rot = _rotation(ground_q)
    return RobotModel(
        model=model,
        morphology=morphology,
        scenario=scenario,
        constants=constants,
        layout=lay,
        qpos_body_module=np.array([jq(f"{leg}_body_module") for leg in LEG_NAMES]),
        qpos_swing=np.array([jq(f"{leg}_swing") for leg in LEG_NAMES]),
        qpos_lift=np.array([jq(f"{leg}_lift") for leg in LEG_NAMES]),
        qpos_knee=np.array([jq(f"{leg}_knee") for leg in LEG_NAMES]),
        qpos_foot=np.array([jq(f"{leg}_foot_spring") for leg in LEG_NAMES]),
        qvel_joints=qvel,
        actuator=actuator,
        sensor_foot_touch=np.array([model.sensor_adr[model.sensor(f"{leg}_touch").id] for leg in LEG_NAMES]),
        sensor_body_contact=int(model.sensor_adr[model.sensor("body_contact").id]),
        sensor_actuator_force=int(model.sensor_adr[model.sensor(f"{LEG_NAMES[0]}_{UNIT_KINDS[0]}_force").id]),
        sensor_actuator_velocity=int(model.sensor_adr[model.sensor(f"{LEG_NAMES[0]}_{UNIT_KINDS[0]}_velocity").id]),
        torso_body=model.body("torso").id,
        torso_pos0=_torso_start(ground_q, morphology.body_height),
        torso_quat0=ground_q,
        walk_dir=rot[:, 0].copy(),
        ground_normal=rot[:, 2].copy(),
        slope_rotation=rot,
    )
