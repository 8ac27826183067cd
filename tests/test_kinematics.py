import numpy as np
import pytest
from hypothesis import given, strategies as st

from hexapod_gym.constants import DEFAULT_CONSTANTS, JointLimits
from hexapod_gym.kinematics import leg_fk, leg_ik

LIM = DEFAULT_CONSTANTS.joint_limits
WIDE = JointLimits(swing=(-3.2, 3.2), lift=(-3.2, 3.2), knee=(0.0, 3.2))


@given(swing=st.floats(-0.9, 0.9), lift=st.floats(-0.6, 1.4), knee=st.floats(0.3, 2.6),
       lf=st.floats(0.10, 0.20), lt=st.floats(0.10, 0.18), side=st.sampled_from([1.0, -1.0]))
def test_fk_of_ik_is_identity_for_reachable_targets(swing, lift, knee, lf, lt, side):
    p = leg_fk(swing, lift, knee, lf, lt, side)
    ik = leg_ik(p, lf, lt, side, LIM)
    if not ik.failed:
        np.testing.assert_allclose(leg_fk(ik.swing, ik.lift, ik.knee, lf, lt, side), p, atol=1e-9)
        # knee-up solution: the unique one within the limits here, so the angles come back too
        np.testing.assert_allclose([ik.swing, ik.lift, ik.knee], [swing, lift, knee], atol=1e-7)


def test_known_pose_by_hand():
    # femur horizontal outward (lift 0), tibia straight down (knee 90°): foot at (0, s·Lf, −Lt)
    for side in (1.0, -1.0):
        p = leg_fk(0.0, 0.0, np.pi / 2, 0.16, 0.12, side)
        np.testing.assert_allclose(p, [0.0, side * 0.16, -0.12], atol=1e-12)
        ik = leg_ik(p, 0.16, 0.12, side, LIM)
        assert not ik.failed
        np.testing.assert_allclose([ik.swing, ik.lift, ik.knee], [0.0, 0.0, np.pi / 2], atol=1e-9)
    # positive swing moves the foot forward on both sides
    assert leg_fk(0.3, 0.0, np.pi / 2, 0.16, 0.12, 1.0)[0] > 0
    assert leg_fk(0.3, 0.0, np.pi / 2, 0.16, 0.12, -1.0)[0] > 0


def test_unreachable_target_is_clamped_and_counted():
    lf, lt = 0.16, 0.12
    far = np.array([0.0, 0.5, -0.1])  # 0.51 m away, reach is 0.28 m
    ik = leg_ik(far, lf, lt, 1.0, WIDE)
    assert ik.failed
    reached = leg_fk(ik.swing, ik.lift, ik.knee, lf, lt, 1.0)
    assert np.linalg.norm(reached) == pytest.approx(lf + lt, abs=1e-6)
    # on the same ray: the nearest reachable point
    np.testing.assert_allclose(reached / np.linalg.norm(reached), far / np.linalg.norm(far), atol=1e-6)
    near = np.array([0.0, 0.01, -0.01])  # inside the inner shell |Lf − Lt| = 0.04
    assert leg_ik(near, lf, lt, 1.0, WIDE).failed


def test_joint_limit_violation_is_clamped_and_counted():
    p = leg_fk(0.0, 0.0, np.pi / 2, 0.16, 0.12, 1.0)
    behind = np.array([-p[1], 0.02, p[2]])  # needs a swing of ≈ −86°, limit −60°
    ik = leg_ik(behind, 0.16, 0.12, 1.0, LIM)
    assert ik.failed
    assert ik.swing == pytest.approx(LIM.swing[0])


def test_vectorised_over_samples_and_legs():
    targets = np.zeros((5, 6, 3))
    targets[..., 1] = np.array([1, 1, 1, -1, -1, -1]) * 0.15
    targets[..., 2] = -0.1
    ik = leg_ik(targets, np.full(6, 0.16), np.full(6, 0.12), np.array([1, 1, 1, -1, -1, -1.0]), LIM)
    assert ik.swing.shape == (5, 6) and not ik.failed.any()
