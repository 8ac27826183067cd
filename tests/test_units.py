"""Files read by their units: ``hexapod_gym.units`` (values with units, strict JSON/YAML), morphology files
through it, and duplicate keys refused in scenario words."""

from __future__ import annotations

import json
import math

import pytest

from hexapod_gym.app.cli import main
from hexapod_gym.morphology_io import load_morphology_file
from hexapod_gym.scenarios import scenario_set
from hexapod_gym.units import UNITS, DuplicateKeyError, load_json, load_yaml, read_quantity


@pytest.mark.parametrize("value, si, expected", [
    ("95 mm", "m", 0.095), ("95mm", "m", 0.095), ({"value": 95, "unit": "mm"}, "m", 0.095), ("9.5 cm", "m", 0.095),
    (0.095, "m", 0.095), ("0.095", "m", 0.095), ("1e-3 m", "m", 0.001),
    ("19.6 kN/m", "N/m", 19600.0), ("100 N·s/m", "N·s/m", 100.0), ("100 N*s/m", "N·s/m", 100.0),
    ("100 Ns/m", "N·s/m", 100.0), ("20 g", "kg", 0.02), ("45 deg", "rad", math.pi / 4), ("1 rad", "deg", 180 / math.pi),
    ("12 V", "V", 12.0), ("4.1 ohm", "Ω", 4.1), ("200 mΩ", "Ω", 0.2), ("10 mN·m", "N·m", 0.01), ("10 mNm", "N·m", 0.01),
    ("500 ms", "s", 0.5), ("74 Wh", "J", 266400.0), ("2.5 g·cm²", "kg·m²", 2.5e-7), (134, None, 134.0),
])
def test_a_value_with_a_unit_is_converted_to_the_si_unit(value, si, expected):
    assert read_quantity(value, si, "key") == pytest.approx(expected, rel=1e-15)


def test_milli_units_convert_exactly():
    # 95 mm is the float nearest 0.095, not 95 × 1e-3 (which is not)
    assert read_quantity("95 mm", "m", "k") == 0.095 and read_quantity("7 cm", "m", "k") == 0.07


@pytest.mark.parametrize("value, si, expected", [
    ("95 furlong", "m", "key: 'furlong' is not a known unit; accepted: m, cm, mm (a bare number is m)"),
    ("95 kg", "m", "key: 'kg' is not a unit of this quantity; accepted: m, cm, mm"),
    ("3 mm", None, "key: 'mm' is not a unit of this quantity; accepted: a bare number (the field has no unit)"),
    ("abc", "m", "key: 'abc' is not a number"),
    ("nan m", "m", "is not a number"),
    (True, "m", "key: must be a number, got bool True"),
    ([1], "m", "key: must be a number, got list"),
    ({"value": 1, "unit": "mm", "note": 2}, "m", "key: a value with a unit is {value: NUMBER, unit: UNIT}"),
    ({"value": "95", "unit": "mm"}, "m", "key: value must be a number when the unit is given apart"),
    (float("inf"), "m", "key: inf is not finite"),
])
def test_an_unknown_unit_or_a_wrong_dimension_is_a_one_line_error(value, si, expected):
    with pytest.raises(ValueError) as exc:
        read_quantity(value, si, "key")
    assert expected in str(exc.value) and "\n" not in str(exc.value)


def test_every_accepted_unit_has_a_positive_finite_factor():
    for si, accepted in UNITS.items():
        assert accepted[si] == 1.0
        assert all(math.isfinite(f) and f > 0 for f in accepted.values())


@pytest.mark.parametrize("load, text", [(load_json, '{"a": 1, "b": {"c": 1, "c": 2}}'),
                                         (load_yaml, "a: 1\nb:\n  c: 1\n  c: 2\n"), (load_yaml, "a: 1\na: 1\n")])
def test_duplicate_keys_are_errors(load, text):
    with pytest.raises(DuplicateKeyError, match="duplicate key"):
        load(text)


def test_strict_loaders_read_what_the_standard_ones_read():
    assert load_yaml("a: 1\nb: [1, {c: x}]\n") == {"a": 1, "b": [1, {"c": "x"}]}
    # a key written beside a merged mapping overrides it (YAML's merge key), which is not a duplicate
    assert load_yaml("base: &b {x: 1, y: 2}\nd:\n  <<: *b\n  x: 3\n")["d"] == {"x": 3, "y": 2}
    assert load_json('{"a": [1, {"b": 2.5}]}') == {"a": [1, {"b": 2.5}]}
    with pytest.raises(ValueError, match="not a JSON number"):
        load_json('{"a": NaN}')


# ---------------------------------------------------------------------------------------------- morphology files
def test_a_summary_with_units_gives_si_values(tmp_path):
    f = tmp_path / "summary.json"
    f.write_text(json.dumps({"best_parameters": {"body_height": {"value": 95, "unit": "mm"},
                                                 "foot_spring_stiffness": {"value": 19.6, "unit": "kN/m"},
                                                 "foot_damping": {"value": 319, "unit": "N*s/m"}}}))
    m = load_morphology_file(f)
    assert (m.body_height, m.foot_spring_stiffness, m.foot_damping) == (0.095, 19600.0, 319.0)


def test_a_run_summary_reads_back_as_its_values(tmp_path):
    f = tmp_path / "summary.json"
    f.write_text(json.dumps({"best_parameters": {"body_height": {"value": 0.1, "unit": "m"},
                                                 "foot_damping": {"value": 300.0, "unit": "N*s/m"}}}))
    m = load_morphology_file(f)
    assert (m.body_height, m.foot_damping) == (0.1, 300.0)


@pytest.mark.parametrize("name, text, expected", [
    ("m.json", '{"best_parameters": {"body_height": {"value": 95, "unit": "furlong"}}}',
     "'furlong' is not a known unit"),
    ("m.json", '{"body_height": "95 kg"}', "body_height: 'kg' is not a unit of this quantity"),
    ("m.json", '{"body_height": 0.1, "body_height": 0.09}', "duplicate key 'body_height'"),
    ("m.yaml", "body_height: 0.1\nbody_height: 0.09\n", "duplicate key 'body_height'"),
    ("m.yaml", "body_hieght: 95 mm\n", "unknown morphology parameter 'body_hieght'"),
    ("m.yaml", "body_height: 95 m\n", None),  # valid: 95 m is physically valid, evaluated with a note
])
def test_a_bad_morphology_file_is_a_one_line_error(tmp_path, capsys, name, text, expected):
    f = tmp_path / name
    f.write_text(text)
    if expected is None:
        assert load_morphology_file(f).body_height == 95.0
        return
    assert main(["evaluate", "--file", str(f)]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and expected in err, err


# ---------------------------------------------------------------------------------------------- scenario words
def test_a_scenario_key_given_twice_is_refused():
    with pytest.raises(ValueError, match="'slope_deg' is given twice"):
        scenario_set(["slope_deg=10,slope_deg=20"])


def test_a_scenario_set_whose_weights_are_all_zero_is_refused():
    with pytest.raises(ValueError, match="every scenario weight is 0"):
        scenario_set(["slope_deg=0,weight=0"])
    assert [w.weight for w in scenario_set(["slope_deg=10,weight=0", "flat"])] == [0.0, 1.0]
