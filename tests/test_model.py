import math

import mujoco
import numpy as np
import pytest

from hexapod_gym.constants import DEFAULT_CONSTANTS as C
from hexapod_gym.layout import LEG_NAMES
from hexapod_gym.model import build_model
from hexapod_gym.morphology import Morphology, paper_optimum
from hexapod_gym.scenario import Scenario


def documented_mass(m: Morphology, payload: float = 0.0) -> float:
    ms = C.masses
    width = max(m.outer_leg_y_distance, m.inner_leg_y_distance) + C.geometry.body_width_margin
    legs = 4 * (ms.femur_per_m * m.outer_femur_length + ms.tibia_per_m * m.outer_tibia_length) + 2 * (
        ms.femur_per_m * m.inner_femur_length + ms.tibia_per_m * m.inner_tibia_length)
    fixed = 6 * (ms.body_module_unit + ms.differential_unit + ms.knee_unit + ms.foot)
    return ms.body_shell * width / ms.body_reference_width + ms.electronics + fixed + legs + payload


@pytest.mark.parametrize("morph", [Morphology(), paper_optimum(), Morphology(outer_leg_y_distance=0.13,
                                                                            inner_femur_length=0.175)])
def test_total_mass_is_the_sum_of_the_documented_masses(morph):
    rm = build_model(morph, Scenario(payload_kg=1.5), C)
    assert rm.total_mass == pytest.approx(documented_mass(morph, 1.5), rel=1e-12)


def test_reference_mass_is_5_748_kg():
    assert build_model(Morphology(), Scenario(), C).total_mass == pytest.approx(5.748, abs=1e-9)


def test_same_topology_for_every_morphology_and_scenario():
    a = build_model(Morphology(), Scenario(), C).model
    b = build_model(paper_optimum(), Scenario(slope_deg=-40, payload_kg=2.5, gait="tripod"), C).model
    for attr in ("nq", "nv", "nu", "nbody", "njnt", "ngeom", "ntendon", "nsensor"):
        assert getattr(a, attr) == getattr(b, attr)
    assert [a.joint(i).name for i in range(a.njnt)] == [b.joint(i).name for i in range(b.njnt)]
    assert a.nu == 24 and a.nv == 6 + 6 * 5  # 24 actuated DOF + 6 foot springs + floating base


def test_leg_geometry_follows_the_morphology():
    m = Morphology(outer_leg_y_distance=0.08, inner_leg_y_distance=0.12, inner_coxa_x_offset=0.02,
                   inner_coxa_z_offset=-0.004, outer_femur_length=0.15, inner_tibia_length=0.14)
    rm = build_model(m, Scenario(), C)
    model = rm.model
    L1 = model.body("L1_module").pos
    np.testing.assert_allclose(L1, [0.16, 0.04, 0.0])
    np.testing.assert_allclose(model.body("R2_module").pos, [0.02, -0.06, -0.004])
    np.testing.assert_allclose(model.body("R3_tibia").pos, [0, -0.15, 0])  # outer femur length
    np.testing.assert_allclose(model.body("L2_foot").pos, [0, 0.14, 0])  # inner tibia length


def test_electromechanical_parameters_on_joints_and_tendons():
    model = build_model(Morphology(), Scenario(), C).model
    arm = C.motor.rotor_inertia * C.motor.gear_ratio**2
    for leg in LEG_NAMES:
        for j in ("body_module", "knee"):
            jid = model.joint(f"{leg}_{j}").id
            dof = model.jnt_dofadr[jid]
            assert model.dof_armature[dof] == pytest.approx(arm)
            assert model.dof_frictionloss[dof] == C.friction.coulomb
            assert model.dof_damping[dof] == C.friction.viscous
        for unit in ("diff_a", "diff_b"):
            t = model.tendon(f"{leg}_{unit}").id
            assert model.tendon_armature[t] == pytest.approx(arm)
            assert model.tendon_frictionloss[t] == C.friction.coulomb
            assert model.tendon_damping[t] == C.friction.viscous
        foot = model.joint(f"{leg}_foot_spring").id
        assert model.jnt_stiffness[foot] == Morphology().foot_spring_stiffness
        assert model.dof_damping[model.jnt_dofadr[foot]] == Morphology().foot_damping
        np.testing.assert_allclose(model.jnt_range[foot], [-0.01, 0.01])
    assert np.all(model.actuator_gear[:, 0] == C.motor.gear_ratio)
    assert model.opt.timestep == C.simulation.timestep


@pytest.mark.parametrize("slope", [-40.0, 15.0, 30.0])
def test_ground_is_tilted_and_gravity_stays_vertical(slope):
    rm = build_model(Morphology(), Scenario(slope_deg=slope), C)
    np.testing.assert_allclose(rm.model.opt.gravity, [0, 0, -9.80665])
    th = math.radians(slope)
    np.testing.assert_allclose(rm.walk_dir, [math.cos(th), 0, math.sin(th)], atol=1e-12)
    np.testing.assert_allclose(rm.ground_normal, [-math.sin(th), 0, math.cos(th)], atol=1e-12)
    d = mujoco.MjData(rm.model)
    mujoco.mj_forward(rm.model, d)
    ground = rm.model.geom("ground").id
    np.testing.assert_allclose(d.geom_xmat[ground].reshape(3, 3)[:, 2], rm.ground_normal, atol=1e-12)


def test_friction_of_the_scenario_is_the_contact_friction():
    rm = build_model(Morphology(), Scenario(friction=0.4), C)
    m = rm.model
    d = mujoco.MjData(m)
    d.qpos[2] = 0.118
    mujoco.mj_forward(m, d)
    assert m.geom_friction[m.geom("ground").id][0] == 0.4
    assert m.geom_priority[m.geom("ground").id] > m.geom_priority[m.geom("L1_foot").id]


def test_actuator_sensors_are_the_actuator_forces_and_velocities_in_actuator_order():
    """The simulation records the drives at the physics rate through these sensors; they must be MuJoCo's own values."""
    from hexapod_gym.simulation import Simulation

    sim = Simulation(Morphology(), Scenario(slope_deg=15.0))
    for _ in range(40):
        sim.advance()
    d, r, m = sim.data, sim.robot, sim.model
    af, av = r.sensor_actuator_force, r.sensor_actuator_velocity
    assert np.abs(d.actuator_force).max() > 0 and np.abs(d.actuator_velocity).max() > 0
    np.testing.assert_array_equal(d.sensordata[af:af + m.nu], d.actuator_force)
    np.testing.assert_array_equal(d.sensordata[av:av + m.nu], d.actuator_velocity)
    # and the trace's last physics step of the last period is the state MuJoCo ended with
    tr = sim.trace()
    np.testing.assert_array_equal(tr.actuator_force[-1, -1], d.actuator_force)
    np.testing.assert_array_equal(tr.actuator_velocity[-1, -1], d.actuator_velocity)
    np.testing.assert_array_equal(tr.sensordata[-1], d.sensordata)  # the 100 Hz record: each period's last step
