import mujoco
import numpy as np
import pytest
from hypothesis import given, strategies as st

from hexapod_gym import electromechanics as em
from hexapod_gym.constants import DEFAULT_CONSTANTS as C
from hexapod_gym.model import _dcmotor, build_model, differential_matrix
from hexapod_gym.morphology import Morphology
from hexapod_gym.scenario import Scenario


def _single_motor():
    spec = mujoco.MjSpec()
    body = spec.worldbody.add_body(name="b")
    body.add_joint(name="j", type=mujoco.mjtJoint.mjJNT_HINGE, axis=[0, 0, 1])
    body.add_geom(type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.05, 0, 0], mass=1.0)
    act = spec.add_actuator(name="a", target="j", trntype=mujoco.mjtTrn.mjTRN_JOINT)
    _dcmotor(act, C)
    m = spec.compile()
    return m, mujoco.MjData(m)


@given(err=st.floats(-0.05, 0.05), omega=st.floats(-3.0, 3.0), vmax=st.floats(8.0, 12.0))
def test_dcmotor_is_the_voltage_mode_pd_clamped_to_the_battery(err, omega, vmax):
    """MuJoCo's dcmotor with our gains = τ = K/R·(clamp(Kp·e − Kd·ω_m, ±U) − K·ω_m), motor side."""
    m, d = _single_motor()
    m.actuator_gainprm[0, 7] = vmax
    n = C.motor.gear_ratio
    d.qvel[0] = omega
    d.ctrl[0] = n * err  # set-point in motor angle; joint at 0
    mujoco.mj_forward(m, d)
    k, r = C.motor.torque_constant, C.motor.resistance_ohm
    e_m, w_m = n * err, n * omega
    v = np.clip(C.drive.kp_volt_per_rad * e_m - C.drive.kd_volt_s_per_rad * w_m, -vmax, vmax)
    expected = k / r * (v - C.motor.backemf_constant * w_m)
    assert d.actuator_force[0] == pytest.approx(expected, rel=1e-9, abs=1e-12)
    # and the terminal voltage we reconstruct from torque and speed is the clamped drive voltage
    assert em.motor_voltage(d.actuator_force[0], d.actuator_velocity[0], C) == pytest.approx(v, abs=1e-9)


def test_differential_joint_torques_are_G_transpose_motor_unit_torques():
    rm = build_model(Morphology(), Scenario(), C)
    m, d = rm.model, mujoco.MjData(rm.model)
    mujoco.mj_forward(m, d)
    rng = np.random.default_rng(1)
    d.ctrl[:] = rng.normal(0, 2.0, m.nu)  # arbitrary motor set-points
    mujoco.mj_forward(m, d)
    G = differential_matrix(C.drive.differential_coefficient)
    for leg in range(6):
        a, b = rm.actuator[leg, 1], rm.actuator[leg, 2]
        unit = C.motor.gear_ratio * d.actuator_force[[a, b]]
        swing_dof, lift_dof = rm.qvel_joints[leg, 1], rm.qvel_joints[leg, 2]
        np.testing.assert_allclose(d.qfrc_actuator[[swing_dof, lift_dof]], G.T @ unit, rtol=1e-12, atol=1e-12)
        knee = rm.actuator[leg, 3]
        assert d.qfrc_actuator[rm.qvel_joints[leg, 3]] == pytest.approx(C.motor.gear_ratio * d.actuator_force[knee])


def test_table1_torque_capacities():
    G = differential_matrix(C.drive.differential_coefficient)
    # two 1.0 N·m units: 1.5 N·m continuous on each differential joint (paper Table 1)
    assert np.max(np.abs(G.T @ [1.0, 1.0])) == pytest.approx(1.5)
    assert np.max(np.abs(G.T @ [1.0, -1.0])) == pytest.approx(1.5)
    assert np.max(np.abs(G.T @ [1.5, 1.5])) == pytest.approx(2.25)


def test_battery_sags_by_internal_resistance():
    i = np.array([0.0, 1.0, 7.5])
    np.testing.assert_allclose(em.battery_voltage(i, C), 12.0 - 0.2 * i)


def test_linear_driver_sums_absolute_currents_pwm_balances_power():
    cur = np.array([[0.5, -0.3, 0.2]])
    volt = np.array([[6.0, 4.0, -1.0]])
    assert em.battery_current(cur, volt, C, "linear")[0] == pytest.approx(1.0)
    i = em.battery_current(cur, volt, C, "pwm")[0]
    p = 6.0 * 0.5 + 0.0 + 0.0  # only motors taking power count: v·i = 3, −1.2, −0.2
    assert (12.0 - 0.2 * i) * i == pytest.approx(p)
    with pytest.raises(ValueError, match="driver 'mosfet' is unknown"):
        em.battery_current(cur, volt, C, "mosfet")



def test_the_running_supply_gives_the_battery_equations_in_the_loops_forms():
    """``Supply`` (what the simulation loop steps with): its currents are the battery equations' (the linear
    driver's Σ|τ|/(η·Kt) within rounding of Σ|τ/(η·Kt)|), its voltage clamp the sagged battery within [0, U₀],
    its period power the mean of U·I over the steps, and the loop's in-place form the same bits."""
    rng = np.random.default_rng(3)
    tau = rng.normal(0, 0.02, (4, 20, 24))  # 4 periods × 20 physics steps × 24 drives [N·m]
    omega = rng.normal(0, 50.0, tau.shape)  # [rad/s]
    kt = C.motor.torque_constant * C.motor.gearhead_efficiency
    for driver in em.DRIVERS:
        sup = em.Supply(C, driver)
        i = sup.step_current(tau, omega)
        np.testing.assert_allclose(i, em.battery_current(tau / kt, em.motor_voltage(tau, omega, C), C, driver),
                                   rtol=1e-14)
        out = np.zeros(20)
        assert np.array_equal(sup.step_current(tau[2], omega[2], out=out, work=np.zeros((20, 24))), i[2])
        u = 12.0 - 0.2 * i
        np.testing.assert_allclose(sup.period_power(i), (u * i).mean(axis=1), rtol=1e-14)
        assert sup.last_power(i[1], float(i[1].mean())) == pytest.approx(sup.period_power(i)[1], rel=1e-13)
    sup = em.Supply(C)
    assert sup.voltage_limit(5.0) == pytest.approx(12.0 - 0.2 * 5.0)
    assert sup.voltage_limit(100.0) == 0.0 and sup.voltage_limit(-1.0) == 12.0  # a battery cannot go below 0 V
    with pytest.raises(ValueError, match="driver 'mosfet' is unknown; valid: linear, pwm"):
        em.Supply(C, "mosfet")

def test_trace_battery_voltage_and_energy_follow_the_battery_model(initial_traces):
    tr = initial_traces[0.0]
    np.testing.assert_allclose(tr.battery_voltage, 12.0 - 0.2 * tr.battery_current, rtol=0, atol=1e-12)
    # the per-period power is the mean of the physics-rate U·I, so it is below U_mean·I_mean (U falls as I rises)
    assert np.all(tr.battery_power <= tr.battery_voltage * tr.battery_current + 1e-9)
    # the drives were clamped to the sagging battery voltage, not to 12 V
    w = tr.window
    assert tr.drive_voltage_limit[w].max() < 12.0
    np.testing.assert_allclose(tr.drive_voltage_limit[1:], tr.battery_voltage[:-1], rtol=0, atol=1e-12)


def _motor_input_power(tr):
    """Electrical power each motor takes, ``max(u·i, 0)`` per physics step [W], (n, substeps, 24): the DC motor's
    terminal voltage and current (``em.motor_voltage``, ``em.motor_current``) of the recorded drive."""
    u = em.motor_voltage(tr.actuator_force, tr.actuator_velocity, C)
    i = em.motor_current(tr.actuator_force, C)
    return np.maximum(u * i, 0.0)


def test_pwm_driver_end_to_end_the_battery_delivers_what_the_motors_take():
    """``EvaluationSettings(driver="pwm")`` through ``evaluate`` and the env.  Power balance of an ideal switching
    driver:
    at every physics step the battery's output ``U_bat·I_sum`` is the motors' electrical input Σ max(u·i, 0),
    so the recorded battery power is its mean over each period.  A linear driver draws Σ|i| at ``U_bat`` ≥ |u|,
    so it takes at least that (it burns the difference), and the same walk costs more energy per metre.  The env's
    episode is the same simulation: its fitness is ``evaluate``'s, its running energy term reaches it."""
    import gymnasium as gym

    from hexapod_gym.evaluate import evaluate
    from hexapod_gym.fitness import EvaluationSettings

    pwm, linear = EvaluationSettings(measured_cycles=1, driver="pwm"), EvaluationSettings(measured_cycles=1)
    res = evaluate(Morphology(), ["flat"], pwm, return_traces=True)
    tr = res.traces["flat"]
    assert tr.driver == "pwm" and tr.completed
    w = tr.window
    np.testing.assert_allclose(tr.battery_power[w], _motor_input_power(tr)[w].sum(axis=2).mean(axis=1), rtol=1e-9)
    lin = evaluate(Morphology(), ["flat"], linear, return_traces=True)
    lt = lin.traces["flat"]
    assert np.all(lt.battery_power[w] >= _motor_input_power(lt)[w].sum(axis=2).mean(axis=1) - 1e-9)
    e_pwm, e_lin = res.objectives["flat"].energy, lin.objectives["flat"].energy
    assert e_pwm < 0.8 * e_lin  # measured 0.33 (initial structure, flat, one cycle: 536 against 1636 J/m)
    env = gym.make("Szabadka3-Flat-v0", settings=pwm, trace_in_info=False)
    env.reset(seed=0)
    total, energy_share, done = 0.0, 0.0, False
    while not done:
        _, r, term, trunc, info = env.step(np.zeros(24, np.float32))
        total, energy_share, done = total + r, energy_share + info.get("reward_energy", 0.0), term or trunc
    assert info["fitness"] == res.fitness["flat"] and info["objectives"]["energy"] == e_pwm
    assert total == pytest.approx(-res.fitness["flat"], rel=1e-12)
    assert -energy_share == pytest.approx(e_pwm / res.references["flat"].energy, rel=1e-9)
