import math

import numpy as np
import pytest
from hypothesis import given, strategies as st

from hexapod_gym.morphology import PARAMETER_NAMES, PARAMETERS, Morphology, paper_optimum

#: The paper's Table 2 (Burkus et al. 2022), typed in from the paper, in mm / N/m / N·s/m: name, initial value,
#: optimisation limits ("+/-40 mm" about the initial value written out).  An oracle independent of the
#: shipped data/parameters.csv the package reads.
TABLE_2 = (
    ("outer_leg_y_distance", 100, 60, 140),  # Y distance between legs within the outer pairs, +/-40 mm
    ("inner_leg_y_distance", 100, 60, 140),  # ... within the inner pair, +/-40 mm
    ("inner_coxa_x_offset", 0, -40, 40),
    ("inner_coxa_z_offset", 0, -5, 5),
    ("outer_femur_length", 160, 140, 180),
    ("inner_femur_length", 160, 160, 180),
    ("outer_tibia_length", 120, 120, 160),
    ("inner_tibia_length", 120, 120, 160),
    ("electronics_cog_x_offset", 0, -50, 50),
    ("electronics_cog_z_offset", 0, -50, 50),
    ("foot_spring_stiffness", 10000, 15000, 20000),  # N/m
    ("foot_damping", 100, 50, 500),  # N·s/m
    ("body_height", 120, 70, 120),
    ("trajectory_height", 50, 10, 100),
    ("trajectory_length", 40, 45, 50),
    ("outer_trajectory_x_offset", 0, -40, 40),
    ("inner_trajectory_x_offset", 0, -40, 40),
    ("outer_trajectory_y_offset", 160, 120, 140),
    ("inner_trajectory_y_offset", 160, 120, 200),
)


def test_the_nineteen_parameters_have_the_initial_values_and_limits_of_the_paper_table_2():
    """Names in the paper's order, initial structure and search box as printed in Table 2 (lengths in m)."""
    assert PARAMETER_NAMES == tuple(row[0] for row in TABLE_2)
    m = Morphology()
    for name, initial, lower, upper in TABLE_2:
        scale = 1.0 if name in ("foot_spring_stiffness", "foot_damping") else 1e-3  # mm → m
        assert getattr(m, name) == pytest.approx(initial * scale, abs=1e-12), name
        spec = Morphology.spec(name)
        assert (spec.lower, spec.upper) == pytest.approx((lower * scale, upper * scale), abs=1e-12), name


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


def test_table7_columns_are_the_shipped_table_s_and_the_final_structure_is_one_of_them():
    from importlib import resources

    import pandas as pd

    from hexapod_gym.morphology import PAPER_FINAL_COLUMN, TABLE7_COLUMNS

    with resources.files("hexapod_gym").joinpath("data/paper_table7.csv").open() as f:
        header = list(pd.read_csv(f).columns)
    assert TABLE7_COLUMNS == tuple(header[1:]) and header[0] == "name"
    assert PAPER_FINAL_COLUMN in TABLE7_COLUMNS
    assert paper_optimum() == paper_optimum(PAPER_FINAL_COLUMN)
