import csv
import math
from importlib import resources

import numpy as np
import pytest
from hypothesis import given, strategies as st

from hexapod_gym.morphology import PARAMETER_NAMES, PARAMETERS, Morphology, paper_optimum


def _csv_rows():
    text = resources.files("hexapod_gym").joinpath("data/parameters.csv").read_text()
    return list(csv.DictReader(text.splitlines()))


def test_nineteen_parameters_in_csv_order_with_initial_values():
    rows = _csv_rows()
    assert len(PARAMETERS) == 19
    assert PARAMETER_NAMES == tuple(r["name"] for r in rows)
    m = Morphology()
    for r in rows:
        assert getattr(m, r["name"]) == float(r["initial"])
        spec = Morphology.spec(r["name"])
        assert (spec.lower, spec.upper) == (float(r["lower"]), float(r["upper"]))


def test_initial_structure_is_valid_although_outside_three_search_limits():
    assert sorted(Morphology.initial().outside_search_limits()) == sorted(
        ["foot_spring_stiffness", "trajectory_length", "outer_trajectory_y_offset"])


def test_vector_roundtrip_and_mapping_subset():
    m = Morphology(body_height=0.1, foot_damping=250.0)
    v = m.to_vector()
    assert v.shape == (19,)
    assert Morphology.from_vector(v) == m
    assert Morphology.coerce({"body_height": 0.1, "foot_damping": 250.0}) == m
    assert Morphology.coerce(list(v)) == m
    assert Morphology.coerce(m) is m
    assert m.replace(body_height=0.09).body_height == 0.09


@pytest.mark.parametrize("bad", [{"body_hieght": 0.1}, {"nope": 1, "body_height": 0.1}])
def test_unknown_name_is_named(bad):
    with pytest.raises(ValueError, match="unknown morphology parameter.*valid names"):
        Morphology.from_mapping(bad)


@pytest.mark.parametrize("value", [math.nan, math.inf, -math.inf])
def test_non_finite_rejected_with_name_and_range(value):
    with pytest.raises(ValueError, match=r"'outer_femur_length' must be finite.*valid range \(0.016, inf\) m"):
        Morphology(outer_femur_length=value)


@pytest.mark.parametrize("name,low", [("outer_femur_length", "0.016"), ("inner_tibia_length", "0.025"),
                                      ("outer_leg_y_distance", "0"), ("foot_spring_stiffness", "0"),
                                      ("inner_trajectory_y_offset", "0")])
def test_non_positive_rejected(name, low):
    with pytest.raises(ValueError, match=f"'{name}' = 0 .*not physically valid: valid range \\({low}, inf\\)"):
        Morphology(**{name: 0.0})


def test_physical_ranges_of_offsets():
    with pytest.raises(ValueError, match="inner_coxa_x_offset.*between the front and rear legs"):
        Morphology(inner_coxa_x_offset=0.16)
    with pytest.raises(ValueError, match="body_height.*clear the ground"):
        Morphology(body_height=0.02)
    with pytest.raises(ValueError, match="foot_damping.*not negative"):
        Morphology(foot_damping=-1.0)
    Morphology(foot_damping=0.0, trajectory_height=0.0, trajectory_length=0.0)  # zero is allowed here


@pytest.mark.parametrize("value", ["0.1", True, None, [0.1]])
def test_wrong_types_rejected(value):
    with pytest.raises(ValueError, match="'body_height' must be a real number"):
        Morphology(body_height=value)


def test_vector_shape_and_content_errors():
    with pytest.raises(ValueError, match=r"shape \(19,\)"):
        Morphology.from_vector(np.zeros(18))
    with pytest.raises(ValueError, match="19 real numbers"):
        Morphology.from_vector(["a"] * 19)
    with pytest.raises(ValueError, match="the string"):
        Morphology.coerce("body_height=0.1")


@given(st.lists(st.floats(0.0, 1.0), min_size=19, max_size=19))
def test_any_point_of_the_search_box_is_valid(u):
    lo = np.array([p.lower for p in PARAMETERS])
    hi = np.array([p.upper for p in PARAMETERS])
    m = Morphology.from_vector(lo + np.array(u) * (hi - lo))
    assert m.outside_search_limits() == []


def test_paper_optimum_second_step_is_filled_from_first_step():
    m = paper_optimum("two_step_second_120x40")
    # optimised in the second step
    assert m.outer_leg_y_distance == pytest.approx(0.06441)
    assert m.body_height == pytest.approx(0.11951)
    # taken from the first step (empty in the second-step column)
    assert m.foot_spring_stiffness == pytest.approx(19592)
    assert m.trajectory_length == pytest.approx(0.04797)
    first = paper_optimum("two_step_first_120x40")
    # not optimised in the first step: initial value
    assert first.outer_leg_y_distance == Morphology().outer_leg_y_distance
    assert first.body_height == pytest.approx(0.08672)
    with pytest.raises(ValueError, match="unknown Table 7 column"):
        paper_optimum("best")
