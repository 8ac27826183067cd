import math

import numpy as np
import pytest

from hexapod_gym.constants import DEFAULT_CONSTANTS as C
from hexapod_gym.gait import foot_trajectory, plan_gait, planned_foot_positions
from hexapod_gym.layout import leg_layout
from hexapod_gym.morphology import Morphology
from hexapod_gym.scenario import GAITS, Scenario

T = 1.05
t = np.arange(0, 4 * T, 0.001)


@pytest.mark.parametrize("gait,on_ground", [("ripple", 4), ("tripod", 3), ("wave", 5)])
def test_duty_factor_and_number_of_feet_on_the_ground(gait, on_ground):
    _, stance = foot_trajectory(t, T, gait, 0.04, 0.05)
    np.testing.assert_allclose(stance.mean(axis=0), GAITS[gait], atol=2e-3)
    counts = stance.sum(axis=1)
    # allowing the one-sample handover at phase boundaries
    assert np.mean(counts == on_ground) > 0.99


def test_ripple_has_one_foot_in_the_air_per_side():
    _, stance = foot_trajectory(t, T, "ripple", 0.04, 0.05)
    left_air = (~stance[:, :3]).sum(axis=1)
    right_air = (~stance[:, 3:]).sum(axis=1)
    assert np.mean((left_air == 1) & (right_air == 1)) > 0.99


def test_trajectory_shape():
    L, h = 0.045, 0.03
    off, stance = foot_trajectory(t, T, "ripple", L, h)
    x, z = off[..., 0], off[..., 2]
    assert x.max() <= L / 2 + L * 0.1 and x.min() >= -L / 2 - L * 0.1  # Hermite swing overshoots a little
    assert np.all(z[stance] == 0) and z.max() == pytest.approx(h, rel=1e-3)
    # stance: straight line at constant speed L / (duty·T) backwards
    v = np.diff(x, axis=0) / 0.001
    inner = stance[1:] & stance[:-1]
    np.testing.assert_allclose(v[inner], -L / (2 / 3 * T), rtol=1e-6)
    # continuity: no jump anywhere (the foot never teleports)
    assert np.abs(np.diff(x, axis=0)).max() < 0.001 * 3 * L / T * 2


def test_plan_protocol_windows():
    m = Morphology()
    lay = leg_layout(m, C)
    plan = plan_gait(m, Scenario(), lay, C)
    dt = C.simulation.control_dt
    n_cycle = round(C.simulation.cycle_period_s / dt)
    n_settle = round(C.simulation.settle_s / dt)
    assert plan.gait_start == n_settle
    assert plan.measure_start == n_settle + n_cycle
    assert plan.measure_stop - plan.measure_start == 3 * n_cycle
    assert not plan.ik_failed.any()
    # planned feet (FK of the commanded angles) are where the trajectory says
    np.testing.assert_allclose(planned_foot_positions(plan, lay), plan.foot_target, atol=1e-9)


def test_on_a_slope_the_legs_are_aligned_with_gravity():
    m = Morphology(outer_trajectory_x_offset=0.02, inner_trajectory_x_offset=-0.01)
    lay = leg_layout(m, C)
    s = Scenario(slope_deg=30)
    plan = plan_gait(m, s, lay, C)
    assert np.all(plan.body_module == pytest.approx(math.radians(30)))
    # the mid-stance foot centre is on the hip's plumb line (body pitched by the slope)
    centre = lay.slope_centres(s.slope_rad)
    rel = centre - lay.attachment
    th = s.slope_rad
    world_x = rel[:, 0] * math.cos(th) - rel[:, 2] * math.sin(th)
    np.testing.assert_allclose(world_x, (lay.trajectory_centre - lay.attachment)[:, 0] * math.cos(th), atol=1e-12)


def test_unreachable_design_counts_ik_failures():
    m = Morphology(body_height=0.35)  # the feet cannot reach the ground 0.35 m below
    plan = plan_gait(m, Scenario(), leg_layout(m, C), C)
    assert plan.ik_failed.all()


def test_period_must_be_whole_control_periods():
    m = Morphology()
    with pytest.raises(ValueError, match="whole number of 0.01 s"):
        plan_gait(m, Scenario(), leg_layout(m, C), C, period_s=1.005)
