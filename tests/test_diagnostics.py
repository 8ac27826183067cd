"""The paper's premises hold for the initial structure with the default conventions (paper §4.4, §6):
it follows its foot trajectory (no drive at its voltage limit, feet off the ground through the planned
swing) and its stance feet do not slide.  Each test fails when the cycle period, the drive gains, the swing
profile or the contact break the premise (the negative controls show that they can fail)."""

from dataclasses import replace

import numpy as np
import pytest

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.diagnostics import foot_tracking_error, liftoff_fraction, saturated_fraction, stance_slip
from hexapod_gym.morphology import paper_optimum
from hexapod_gym.scenario import Scenario
from hexapod_gym.simulation import simulate


@pytest.mark.parametrize("slope", [0.0, 30.0, -30.0])
def test_initial_structure_follows_its_trajectory(initial_traces, slope):
    tr = initial_traces[slope]
    assert saturated_fraction(tr) <= 0.01  # no drive at the battery voltage for more than 1 % of the window
    assert liftoff_fraction(tr) >= 0.95  # feet off the ground for 95 % of the planned swing samples
    assert foot_tracking_error(tr) <= 2.5e-3  # 5 % of the 50 mm step height, RMS


def test_a_faster_walk_or_a_softer_drive_breaks_the_premises():
    """Negative controls: a 0.95 s cycle saturates the drives uphill; the previous cosine lift leaves the feet
    on the ground for more than 5 % of the swing; a drive with half the gain misses the 2.5 mm bound."""
    fast = simulate(None, Scenario(slope_deg=30.0), cycle_period_s=0.95, measured_cycles=1)
    assert saturated_fraction(fast) > 0.01
    cosine = replace(DEFAULT_CONSTANTS, walking=replace(DEFAULT_CONSTANTS.walking, swing_profile="cosine"))
    assert liftoff_fraction(simulate(None, Scenario(), constants=cosine, measured_cycles=1)) < 0.95
    soft = replace(DEFAULT_CONSTANTS, drive=replace(DEFAULT_CONSTANTS.drive, kp_volt_per_rad=1.5))
    assert foot_tracking_error(simulate(None, Scenario(), constants=soft, measured_cycles=1)) > 2.5e-3


@pytest.mark.parametrize("slope", [0.0, 30.0, -30.0])
def test_initial_structure_stance_feet_do_not_slide(slope):
    slip = stance_slip(None, Scenario(slope_deg=slope))
    assert len(slip.contact) == 18
    assert slip.median_contact < 0.5e-3


def test_the_paper_coulomb_coefficient_lets_the_feet_slide_uphill():
    """Negative control: with the paper's μ = 1 the stance feet slide on 30° (measured median ≈ 1.9 mm)."""
    mu = DEFAULT_CONSTANTS.friction.paper_coulomb
    assert mu == 1.0 and stance_slip(None, Scenario(slope_deg=30.0, friction=mu)).median_contact > 0.5e-3


def test_a_rolling_foot_moves_its_centre_without_sliding():
    """On a slope the gravity-aligned swing axis rolls the spherical foot: its centre moves by r·Δθ while the
    contact point stays (the reason sliding is measured at the contact point)."""
    slip = stance_slip(None, Scenario(slope_deg=-30.0))
    assert np.median(slip.centre) > 2 * slip.median_contact


def test_initial_structure_walks_40_degrees_uphill():
    tr = simulate(None, Scenario(slope_deg=40.0))
    commanded = tr.commanded_speed * (tr.planned_stop - tr.measure_start) * tr.dt
    assert tr.completed and tr.displacement() / commanded >= 0.85


@pytest.mark.parametrize("slope", [0.0, 30.0, -30.0])
def test_paper_final_structure_stance_feet_do_not_slide(slope):
    slip = stance_slip(paper_optimum(), Scenario(slope_deg=slope))
    tr = slip.trace
    w = slice(tr.measure_start, tr.measure_stop)
    assert slip.median_contact < 0.5e-3
    assert np.mean(tr.foot_force[w][tr.stance[w].astype(bool)] <= 0) < 0.01  # the stance feet carry load (no hop)


def test_a_1_ms_step_makes_the_stiff_feet_hop():
    """Negative control for the time step: at 1 ms the paper's final structure (19.6 kN/m, 319 N·s/m
    on a 20 g foot) hops at about 31 Hz on flat ground — its stance feet lose contact in part of their
    mid-stance samples and slide about 1.4 mm per stance; the default step resolves it (the test above)."""
    coarse = replace(DEFAULT_CONSTANTS, simulation=replace(DEFAULT_CONSTANTS.simulation, timestep=0.001))
    slip = stance_slip(paper_optimum(), Scenario(), constants=coarse)
    tr = slip.trace
    w = slice(tr.measure_start, tr.measure_stop)
    assert DEFAULT_CONSTANTS.simulation.timestep < 0.001
    assert np.mean(tr.foot_force[w][tr.stance[w].astype(bool)] <= 0) > 0.05
    assert slip.median_contact > 0.5e-3
