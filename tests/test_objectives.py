"""Each objective on a small hand-made trace whose answer is worked out in the comments."""

import dataclasses
import math
from types import SimpleNamespace

import numpy as np
import pytest

from hexapod_gym import electromechanics as em, objectives as ob
from hexapod_gym.constants import DEFAULT_CONSTANTS as C, GRAVITY
from hexapod_gym.model import differential_matrix


def test_energy_per_metre_by_hand():
    # E = (10 + 20 + 30) W × 0.01 s = 0.6 J over Δx = 0.2 m → 3 J/m
    assert ob.energy_per_metre([10.0, 20.0, 30.0], 0.01, 0.2) == pytest.approx(3.0)
    # CoT = 3 J/m / (5 kg × 9.80665 m/s²) = 0.0611827...
    assert ob.cost_of_transport([10.0, 20.0, 30.0], 0.01, 0.2, 5.0) == pytest.approx(3.0 / (5 * GRAVITY))


@pytest.mark.parametrize("dx", [0.0, -0.05, 1e-6])
def test_zero_or_negative_displacement_is_charged_per_millimetre_not_infinite(dx):
    # no progress: Δx is floored at 1 mm, so 0.6 J costs 600 J/m — finite and documented
    f = ob.energy_per_metre([10.0, 20.0, 30.0], 0.01, dx)
    assert f == pytest.approx(0.6 / ob.MIN_DISPLACEMENT_M) and math.isfinite(f)


def test_dexterity_by_hand():
    # one failure among 4 IK evaluations, penalty 10 → 2.5
    assert ob.dexterity([[False, True], [False, False]], penalty=10.0) == pytest.approx(2.5)
    assert ob.dexterity(np.zeros((5, 6), bool)) == 0.0
    assert ob.dexterity(np.ones((5, 6), bool), penalty=7.0) == pytest.approx(7.0)


def test_translational_motion_by_hand():
    t = np.array([0.0, 1.0, 2.0, 3.0])
    # x = 2t + 0.01·[1, −1, −1, 1]: the residual is orthogonal to 1 and t, so the fit is 2t and rms e_x = 0.01
    x = 2 * t + 0.01 * np.array([1, -1, -1, 1])
    # e_y = y − y₀ = [0, .003, 0, −.003] → rms = sqrt(2·9e-6/4) = 0.0021213
    y = np.array([0.0, 0.003, 0.0, -0.003])
    # e_z = z − mean = [0, .02, 0, −.02] → rms = sqrt(2·4e-4/4) = 0.0141421
    z = np.array([0.1, 0.12, 0.1, 0.08])
    assert ob.translational_motion(t, np.c_[x, y, z]) == pytest.approx(math.sqrt(2e-4))
    # without the z wobble, e_x dominates
    assert ob.translational_motion(t, np.c_[x, y, np.full(4, 0.1)]) == pytest.approx(0.01)


def test_rotational_motion_by_hand():
    # roll constant 0.01 rad: steady, no motion → 0; pitch alternates ±0.02 rad about 0 → rms 0.02 rad;
    # yaw [0, 0.01] → about its mean ±0.005 → rms 0.005 rad.  f_r = 0.02 rad = 1.14592°
    rpy = np.array([[0.01, 0.02, 0.0], [0.01, -0.02, 0.01]])
    assert ob.rotational_motion(rpy) == pytest.approx(math.degrees(0.02))
    # the steady roll shows up as the attitude offset: 0.01 rad = 0.57296°
    assert ob.attitude_offset(rpy) == pytest.approx(math.degrees(0.01))


def test_vibration_peak_and_rms_by_hand():
    n, dt = 100, 0.01  # 1 s: spectral bins at 1 Hz
    t = np.arange(n) * dt
    a = np.zeros((n, 3))
    a[:, 0] = 3.0 + 2.0 * np.sin(2 * np.pi * 5 * t)  # DC 3 removed; amplitude 2 at 5 Hz
    a[:, 2] = 0.5 * np.cos(2 * np.pi * 10 * t)
    freq, spec = ob.amplitude_spectrum(a, dt)
    assert freq[np.argmax(spec[:, 0])] == pytest.approx(5.0)
    # peak: the largest amplitude over all axes = 2
    assert ob.vibration(a, dt, "peak") == pytest.approx(2.0)
    # rms over the 50 bins: x has one bin of 2 → sqrt(4/50) = 0.282843
    assert ob.vibration(a, dt, "rms") == pytest.approx(math.sqrt(4 / 50))
    with pytest.raises(ValueError, match="vibration kind 'max' is unknown"):
        ob.vibration(a, dt, "max")


def test_torque_differences_by_hand():
    # rms torques 1, 2, 3, 4 → mean 2.5, squared deviations 2.25, .25, .25, 2.25 → std sqrt(1.25)
    assert ob.torque_differences([1.0, 2.0, 3.0, 4.0]) == pytest.approx(math.sqrt(1.25))
    assert ob.torque_differences([0.7] * 12) == pytest.approx(0.0, abs=1e-12)


def test_constant_signals_score_zero():
    t = np.arange(50) * 0.01
    still = np.c_[0.05 * t, np.full(50, 0.2), np.full(50, 0.118)]  # steady walk, constant y and z
    assert ob.translational_motion(t, still) == pytest.approx(0.0, abs=1e-12)
    assert ob.rotational_motion(np.tile([0.01, -0.02, 0.3], (50, 1))) == pytest.approx(0.0, abs=1e-12)
    assert ob.vibration(np.tile([0.0, 0.0, 9.81], (50, 1)), 0.01) == pytest.approx(0.0, abs=1e-12)


def test_unit_selection():
    assert len(ob.selected_units("differential")) == 12 and len(ob.selected_units("leg")) == 18
    assert len(ob.selected_units("joints")) == 12 and len(ob.selected_units("leg_joints")) == 18
    # body-module units (index 0 of each leg) are never selected; knee (3) only for "leg"
    assert not set(ob.selected_units("leg")) & {0, 4, 8, 12, 16, 20}
    assert not set(ob.selected_units("differential")) & {3, 7, 11, 15, 19, 23}
    with pytest.raises(ValueError, match="torque_units 'all' is unknown"):
        ob.selected_units("all")


def test_objectives_from_trace_use_the_measured_window(initial_traces):
    tr = initial_traces[0.0]
    obj = ob.objectives_from_trace(tr)
    w = tr.window
    # a power record of 10 W over the window's n samples and 1 MW outside it: E = 10 W × n × 10 ms
    power = np.full_like(tr.period_power, 1e6)
    power[w] = 10.0
    hand = ob.objectives_from_trace(dataclasses.replace(tr, period_power=power))
    n = w.stop - w.start
    assert hand.energy_j == pytest.approx(10.0 * n * 0.01, rel=1e-12)
    assert hand.energy == pytest.approx(hand.energy_j / hand.displacement, rel=1e-12)  # Eq. 2: E/Δx
    # three ripple cycles of a 40 mm stride: 3·L/β = 180 mm (test_simulation's kinematic advance)
    assert hand.displacement == obj.displacement == pytest.approx(0.180, rel=0.05)
    assert obj.mass == pytest.approx(5.748)
    assert obj.dexterity == 0.0 and obj.completed_fraction == 1.0 and not obj.fell


def test_the_joint_reading_spreads_the_joint_torques_not_the_unit_torques(initial_traces):
    """f_τ under "joints" is the spread of the RMS of g·(τA ± τB) over the window's physics steps, worked out here
    from the trace's motor torques; under "differential" the spread of the RMS of τA and τB themselves."""
    tr = initial_traces[0.0]
    w, g, n = tr.window, C.drive.differential_coefficient, C.motor.gear_ratio
    units = n * tr.actuator_force[w].reshape(-1, 6, 4)  # every physics step of the window, per leg
    a, b = units[..., 1], units[..., 2]

    def rms(x):
        return np.sqrt(np.mean(x**2, axis=0))

    joints = np.r_[rms(g * (a + b)), rms(g * (a - b))]
    motors = np.r_[rms(a), rms(b)]
    assert ob.objectives_from_trace(tr, torque_units="joints").torque == pytest.approx(np.std(joints), rel=1e-9)
    assert ob.objectives_from_trace(tr, torque_units="differential").torque == pytest.approx(np.std(motors), rel=1e-9)
    knees = rms(units[..., 3])
    assert (ob.objectives_from_trace(tr, torque_units="leg_joints").torque
            == pytest.approx(np.std(np.r_[joints, knees]), rel=1e-9))


def test_joint_torque_is_the_transpose_of_the_differential_by_virtual_work():
    """τ_joint·δq = τ_unit·δm with δm = G·δq, for any torques and displacements."""
    rng = np.random.default_rng(3)
    tau = rng.normal(size=24)
    dq = rng.normal(size=(6, 4))
    dm = dq.copy()
    dm[:, 1:3] = dq[:, 1:3] @ differential_matrix(C.drive.differential_coefficient).T
    assert np.dot(em.joint_torque(tau, C), dq.ravel()) == pytest.approx(np.dot(tau, dm.ravel()), rel=1e-12)


def test_a_leg_at_its_voltage_limit_counts_as_a_failed_position():
    """A drive at the period's clamp fails its leg for that sample; below it (by more than rounding) it does not."""
    nsub = 3
    force, speed = np.zeros((2, nsub, 24)), np.zeros((2, nsub, 24))
    limit = np.array([11.0, 11.0])
    # sample 0: leg 2's knee (actuator 11) reaches exactly 11 V at one step; sample 1: 10.99 V
    for k, volt in ((0, 11.0), (1, 10.99)):
        force[k, 1, 11] = volt / C.motor.resistance_ohm * C.motor.output_torque_constant
    sat = em.saturated(force, speed, limit, C)
    assert sat.shape == (2, 24) and sat[0, 11] and sat.sum() == 1
    tr = SimpleNamespace(ik_failed=np.zeros((2, 6), bool), leg_saturated=sat.reshape(2, 6, 4).any(axis=2))
    tr.ik_failed[1, 0] = True
    failed = ob.dexterity_failures(tr, "ik+saturation")
    assert failed.tolist() == [[False, False, True, False, False, False], [True] + [False] * 5]
    assert ob.dexterity(failed, 10.0) == pytest.approx(10.0 * 2 / 12)
    assert ob.dexterity_failures(tr, "ik").sum() == 1
    with pytest.raises(ValueError, match="dexterity_counts 'none' is unknown"):
        ob.dexterity_failures(tr, "none")


def test_nyquist_bin_is_not_doubled():
    n, dt = 100, 0.01
    a = 0.7 * np.cos(np.pi * np.arange(n))  # amplitude 0.7 at the Nyquist frequency, 50 Hz
    freq, spec = ob.amplitude_spectrum(a[:, None], dt)
    assert freq[-1] == pytest.approx(50.0) and spec[-1, 0] == pytest.approx(0.7)


def test_the_scalar_and_the_array_forms_of_roll_pitch_yaw_agree():
    """``trace.rpy_of`` (one quaternion, the env's per-step form) and ``trace.quat_to_rpy`` (arrays, the trace's)
    are one formula in two forms, side by side; here they are tied, including at the gimbal-lock clip."""
    from hexapod_gym.trace import quat_to_rpy, rpy_of

    rng = np.random.default_rng(0)
    q = rng.standard_normal((200, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    q[0] = [np.sqrt(0.5), 0.0, np.sqrt(0.5), 0.0]  # pitch +90°: the arcsin argument clipped to 1
    np.testing.assert_allclose([rpy_of(*row) for row in q.tolist()], quat_to_rpy(q), rtol=0, atol=1e-14)
