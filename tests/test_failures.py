"""The fall and divergence rules (hexapod_gym.failures): hand-worked states, and the batch form against the single."""

import math
from types import SimpleNamespace

import numpy as np
import pytest

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.failures import WARNINGS, FailureRules, tilt_cosine

NQ, NV = 7, 6  # a free body only: enough for the rules, which read qpos[2:7], qvel[0] and qvel[5]
DT = DEFAULT_CONSTANTS.simulation.control_dt


def rules(normal=(0.0, 0.0, 1.0), stop_on_fall=True, contact=3):
    return FailureRules.of(NQ, normal, contact, DEFAULT_CONSTANTS, stop_on_fall)


def upright(z=0.2, quat=(1.0, 0.0, 0.0, 0.0)):
    s = np.zeros(NQ + NV)
    s[2], s[3:7] = z, quat
    return s


def about_x(deg):
    h = math.radians(deg) / 2
    return (math.cos(h), math.sin(h), 0.0, 0.0)


def quiet_warnings():
    return [SimpleNamespace(number=0) for _ in WARNINGS]


def test_tilt_cosine_is_the_cosine_of_the_angle_between_body_z_and_the_normal():
    for deg in (0.0, 30.0, 44.0, 46.0, 90.0, 135.0):
        assert tilt_cosine(*about_x(deg), 0.0, 0.0, 1.0) == pytest.approx(math.cos(math.radians(deg)), abs=1e-15)
    # on a slope tilted 30° about x the nominal (slope-aligned) body is not tilted
    n = (0.0, -math.sin(math.radians(30)), math.cos(math.radians(30)))
    assert tilt_cosine(*about_x(30.0), *n) == pytest.approx(1.0, abs=1e-15)


def test_the_rules_go_on_for_an_upright_body_and_a_clock_on_time():
    sens = np.zeros(5)
    assert rules().judge(1 * DT, 1, upright(), sens, quiet_warnings()) == ("", "", False)


@pytest.mark.parametrize("deg, fallen", [(44.0, False), (46.0, True), (-46.0, True), (180.0, True)])
def test_a_tilt_beyond_45_degrees_is_a_fall(deg, fallen):
    verdict = rules().judge(DT, 1, upright(quat=about_x(deg)), np.zeros(5), quiet_warnings())
    assert verdict == (("fall_tilt", "", False) if fallen else ("", "", False))
    # without stop_on_fall the same state goes on
    assert rules(stop_on_fall=False).judge(DT, 1, upright(quat=about_x(deg)), np.zeros(5),
                                           quiet_warnings()) == ("", "", False)


def test_body_contact_is_a_fall_and_is_read_at_the_sensor_address():
    sens = np.zeros(5)
    sens[3] = 0.5
    assert rules(contact=3).judge(DT, 1, upright(), sens, quiet_warnings())[0] == "fall_contact"
    assert rules(contact=4).judge(DT, 1, upright(), sens, quiet_warnings())[0] == ""


@pytest.mark.parametrize("index", [2, NQ + 0, NQ + 5])
@pytest.mark.parametrize("bad", [math.nan, math.inf])
def test_a_non_finite_state_diverges_and_is_dropped(index, bad):
    s = upright()
    s[index] = bad
    term, error, drop = rules().judge(DT, 1, s, np.zeros(5), quiet_warnings())
    assert (term, drop) == ("diverged", True) and "finite" in error


def test_a_clock_behind_the_period_diverges_but_half_a_step_of_rounding_does_not():
    half = DEFAULT_CONSTANTS.simulation.timestep / 2
    assert rules().judge(5 * DT - 0.9 * half, 5, upright(), np.zeros(5), quiet_warnings())[0] == ""
    assert rules().judge(4 * DT, 5, upright(), np.zeros(5), quiet_warnings())[:2] == (
        "diverged", "the state stopped being finite or MuJoCo's clock fell behind the period")


@pytest.mark.parametrize("name, words", [("BADQACC", "unstable"), ("CONTACTFULL", "arena full"),
                                         ("INERTIA", "warned INERTIA")])
def test_any_mujoco_warning_diverges_before_anything_else(name, words):
    w = quiet_warnings()
    w[WARNINGS.index(name)].number = 1
    term, error, drop = rules().judge(DT, 1, upright(quat=about_x(90.0)), np.ones(5), w)
    assert (term, drop) == ("diverged", True) and words in error
