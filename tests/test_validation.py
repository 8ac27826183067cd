"""The paper's validation statistics (``hexapod_gym.validation``, §5.5) against a table with published results.

The simulations are replaced by a hand-made table, so the statistics are checked against numbers known
independently of the code: Student's (1908) sleep data of Cushny and Peebles, whose paired t-test is the textbook
example (R's ``t.test(extra ~ group, data = sleep, paired = TRUE)``: t = −4.0621, df = 9, p = 0.002833).
"""

from __future__ import annotations

import pytest

from hexapod_gym import validation
from hexapod_gym.morphology import Morphology, paper_optimum
from hexapod_gym.scenario import Scenario

# extra hours of sleep of ten patients with drug 1 and with drug 2 (Student 1908, Table I)
DRUG_1 = (0.7, -1.6, -0.2, -1.2, -0.1, 3.4, 3.7, 0.8, 0.0, 2.0)
DRUG_2 = (1.9, 0.8, 1.1, 0.1, -0.1, 4.4, 5.5, 1.6, 4.6, 3.4)
T_PUBLISHED, P_PUBLISHED = 4.0621, 0.002833  # drug 2 against drug 1
SLOPES = (-40, -30, -20, -10, 0, 10, 20, 30, 40, 0)  # the tenth: flat with a payload
#: an eleventh scenario, walked by the original only: it is left out of the tests but not of the slope fit
SCENARIOS = tuple(Scenario(slope_deg=s, payload_kg=1.0 if i == 9 else 0.0) for i, s in enumerate(SLOPES)) + (
    Scenario(slope_deg=20, payload_kg=2.5),)


def _fake_objectives(energy_slope: float, with_values: bool = True):
    """Objectives of a structure in a scenario from the table above instead of a simulation: the original is drug
    1, the candidate drug 2; energy is ``100 + energy_slope·slope`` [J/m], plus the patient's value if
    ``with_values``."""
    def objectives(args) -> dict:
        morphology, scenario, _ = args
        i = SCENARIOS.index(scenario)
        original = morphology == Morphology()
        value = (DRUG_1 if original else DRUG_2)[i] if i < 10 else 0.0
        energy = 100.0 + energy_slope * scenario.slope_deg + (value if with_values else 0.0)
        return dict(energy=energy, torque=10.0 + value, rotation=value, fell=(not original and i == 10),
                    diverged=False, no_progress=False, slope_deg=scenario.slope_deg, payload_kg=scenario.payload_kg)
    return objectives


def test_paired_t_test_direction_p_change_and_exclusion_on_student_sleep_data(monkeypatch):
    """t is candidate minus original (positive: the candidate's values are larger), p and n are the textbook's,
    the change is 100·(mean candidate / mean original − 1), a scenario the candidate fails is excluded from the
    tests.  The slope-normalised energies give the energy's own t: in a paired test the slope term cancels."""
    monkeypatch.setattr(validation, "_objectives", _fake_objectives(energy_slope=25.0))
    res = validation.validate(paper_optimum(), Morphology(), scenarios=SCENARIOS)
    tests = res.tests.set_index("objective")
    assert res.excluded == 1 and list(res.compared) == [True] * 10 + [False]
    for name in ("energy", "energy_norm_paper", "energy_norm_fitted", "torque", "rotation"):
        row = tests.loc[name]
        assert row.n == 10
        assert row.t == pytest.approx(T_PUBLISHED, abs=5e-5), name
        assert row.p == pytest.approx(P_PUBLISHED, abs=5e-7), name
    # means by hand: drug 1 0.75 h, drug 2 2.33 h
    rot = tests.loc["rotation"]
    assert (rot.mean_original, rot.mean_candidate) == pytest.approx((0.75, 2.33), abs=1e-12)
    assert rot.change_percent == pytest.approx(100 * (2.33 / 0.75 - 1), abs=1e-9)  # +210.67 %
    assert tests.loc["torque"].change_percent == pytest.approx(100 * (12.33 / 10.75 - 1), abs=1e-9)
    assert (rot.median_original, rot.median_candidate) == pytest.approx((0.35, 1.75), abs=1e-12)


def test_the_slope_coefficient_is_fitted_to_every_scenario_the_original_walks(monkeypatch):
    """Energies exactly on 100 + 3·slope [J/m]: the fitted coefficient is 3 J/m per degree, the scenario the
    candidate fails included (the fit is the original's alone); the paper's normalisation subtracts 39·slope."""
    monkeypatch.setattr(validation, "_objectives", _fake_objectives(energy_slope=3.0, with_values=False))
    res = validation.validate(paper_optimum(), Morphology(), scenarios=SCENARIOS)
    assert res.fitted_slope_coefficient == pytest.approx(3.0, rel=1e-12)
    original = res.table[res.table.structure == "original"]
    assert list(original.energy_norm_fitted) == pytest.approx([100.0] * 11, abs=1e-9)
    assert list(original.energy_norm_paper) == pytest.approx([100.0 - 36.0 * s for s in original.slope_deg], abs=1e-9)
