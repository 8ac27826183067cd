import numpy as np
import pytest

from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings, reference_objectives, scenario_fitness
from hexapod_gym.morphology import Morphology
from hexapod_gym.objectives import Objectives
from hexapod_gym.scenario import Scenario
from hexapod_gym.scenarios import CATALOGUE, PAPER_SET, VALIDATION_GRID, as_weighted_scenarios, scenario_by_id


@pytest.fixture(scope="module")
def initial_result():
    return evaluate(None)


def test_physics_sanity_energy_order_and_payload(initial_result):
    e = {k: v.energy for k, v in initial_result.objectives.items()}
    assert e["uphill30"] > e["flat"] > e["downhill30"]
    loaded = evaluate(None, [Scenario(payload_kg=1.5)])
    assert loaded.objectives["flat-payload1.5kg"].energy > e["flat"]
    assert loaded.objectives["flat-payload1.5kg"].cost_of_transport > 0


def test_unreachable_design_gets_dexterity_penalty_and_still_simulates():
    # feet commanded 0.30 m below a hip whose leg reaches 0.28 m
    res = evaluate(Morphology(body_height=0.30, outer_tibia_length=0.12), [Scenario()])
    obj = res.objectives["flat"]
    assert obj.dexterity > 0
    assert np.isfinite(res.multi_fitness)
    assert "ik_failure" in res.flags["flat"]


def test_weights_and_objective_set_are_configurable(initial_result):
    s = EvaluationSettings(weights={"energy": 2.0, "mass": 1.0, "vibration": 0.5, "translation": 1.0})
    res = evaluate(None, [Scenario()], s)
    assert res.fitness["flat"] == pytest.approx(4.5, abs=1e-12)  # every normalised term is 1 × its weight
    with pytest.raises(ValueError, match="unknown objective 'speed'"):
        EvaluationSettings(weights={"speed": 1.0})
    with pytest.raises(ValueError, match="weight of 'energy' must be a finite number"):
        EvaluationSettings(weights={"energy": -1.0})


def test_multi_scenario_weights():
    res = evaluate(None, [("flat", 3.0), "Szabadka3-Payload0.5kg-v0"])
    assert res.multi_fitness == pytest.approx(3 * 3.0 + 3.0, abs=1e-12)


def test_normalisation_is_per_scenario_and_settings():
    a = reference_objectives(Scenario(), EvaluationSettings())
    b = reference_objectives(Scenario(), EvaluationSettings(measured_cycles=2))
    c = reference_objectives(Scenario(), EvaluationSettings(weights={"energy": 5.0}))  # weights do not change f⁰
    assert a == c
    assert a != b
    assert EvaluationSettings().reference_key(Scenario()) != EvaluationSettings(driver="pwm").reference_key(Scenario())


def _objectives(**values) -> Objectives:
    base = dict.fromkeys(Objectives.__dataclass_fields__, 0.0)
    base.update(fell=False, diverged=False, no_progress=False, completed_fraction=1.0, progress=1.0)
    return Objectives(**{**base, **values})


def test_the_fitness_of_a_non_initial_design_by_hand():
    """Eq. 12 on hand-made objectives: f = f_E/f_E⁰ + f_r/f_r⁰ + f_τ/f_τ⁰ + f_d (f_d not normalised); Eq. 11
    with other weights, mass and vibration among them."""
    ref = _objectives(energy=250.0, rotation=0.4, torque=0.05, mass=5.0, vibration=2.0, translation=0.002)
    obj = _objectives(energy=300.0, rotation=0.2, torque=0.06, mass=4.0, vibration=3.0, translation=0.001,
                      dexterity=0.5)
    assert scenario_fitness(obj, ref) == pytest.approx(1.2 + 0.5 + 1.2 + 0.5, abs=1e-12)  # 3.4
    s = EvaluationSettings(weights={"energy": 2.0, "mass": 1.0, "vibration": 0.5, "translation": 3.0})
    assert scenario_fitness(obj, ref, s) == pytest.approx(2 * 1.2 + 0.8 + 0.5 * 1.5 + 3 * 0.5, abs=1e-12)  # 5.45


def test_fall_penalty_is_finite_and_grows_with_earlier_falls():
    ref = reference_objectives(Scenario())
    base = ref.as_dict()

    def fallen(c):
        d = dict(base, fell=True, completed_fraction=c)
        return Objectives(**d)

    s = EvaluationSettings(fall_penalty=10.0)
    assert scenario_fitness(fallen(1.0), ref, s) == pytest.approx(10.0)
    assert scenario_fitness(fallen(0.0), ref, s) == pytest.approx(20.0)
    assert scenario_fitness(fallen(0.2), ref, s) > scenario_fitness(fallen(0.8), ref, s)


def test_to_frame_has_one_row_per_scenario(initial_result):
    df = initial_result.to_frame()
    assert list(df["scenario"]) == ["flat", "uphill30", "downhill30"]
    for col in ("energy", "rotation", "torque", "dexterity", "energy_term", "fitness", "weight", "slope_deg"):
        assert col in df.columns
    np.testing.assert_allclose(df["energy_term"], 1.0)
    rec = initial_result.flat_record()
    assert rec["uphill30.fitness"] == initial_result.fitness["uphill30"]


def test_catalogue_and_validation_grid():
    ids = [s.env_id for s in CATALOGUE]
    assert len(ids) == 12 and len(set(ids)) == 12
    assert scenario_by_id("hexapod_gym:Szabadka3-Downhill40-v0").scenario.slope_deg == -40
    assert scenario_by_id("Szabadka3-Payload2.5kg-v0").scenario.payload_kg == 2.5
    assert len(VALIDATION_GRID) == 54
    assert sorted({s.slope_deg for s in VALIDATION_GRID}) == list(range(-40, 41, 10))
    assert sorted({s.payload_kg for s in VALIDATION_GRID}) == [0.0, 0.5, 1.0, 1.5, 2.0, 2.5]
    assert [w.weight for w in PAPER_SET] == [2.0, 1.0, 1.0]
    with pytest.raises(ValueError, match="unknown scenario id"):
        scenario_by_id("Szabadka3-Moon-v0")
    with pytest.raises(ValueError, match="scenario names must be unique"):
        as_weighted_scenarios(["flat", "flat"])


def test_a_design_that_does_not_walk_scores_like_a_fall_never_better():
    # a 3 mm stride on 30° uphill: the robot completes the window but covers 12 % of its commanded distance
    res = evaluate(Morphology(trajectory_length=0.003), ["uphill30"], EvaluationSettings(measured_cycles=1))
    (name,) = res.objectives
    obj = res.objectives[name]
    assert not obj.fell and obj.no_progress and obj.progress < 0.25 and "no_progress" in res.flags[name]
    s = EvaluationSettings()
    assert s.fall_penalty <= res.fitness[name] <= 2 * s.fall_penalty
    standing = evaluate(Morphology(trajectory_length=0.0), [Scenario()], EvaluationSettings(measured_cycles=1))
    assert standing.objectives["flat"].progress == 0.0
    assert standing.fitness["flat"] == pytest.approx(2 * s.fall_penalty)  # no stride at all: the worst
    # the penalty falls as the progress rises towards the threshold
    ref = reference_objectives(Scenario())
    base = ref.as_dict()
    scores = [scenario_fitness(Objectives(**dict(base, no_progress=True, progress=p)), ref, s)
              for p in (-0.1, 0.0, 0.1, 0.2)]
    assert scores == sorted(scores, reverse=True) and scores[0] == pytest.approx(20.0)


def test_one_normalisation_for_the_scalar_fitness_and_the_objective_vector():
    """``weighted_terms`` by hand (w·f/f⁰; dexterity w_d·f_d, no reference), a reference that cannot
    normalise named in the error, and the multi-objective vector built from the same terms: for a completed
    run its components minus the repeated IK penalty add up to the Eq. 12 scenario fitness."""
    from hexapod_gym.envs.multi_objective import objective_vector
    from hexapod_gym.fitness import weighted_terms

    obj = {"energy": 2.0, "rotation": 0.3, "torque": 6.0, "dexterity": 0.25}
    ref = {"energy": 4.0, "rotation": 0.6, "torque": 3.0}
    terms = weighted_terms(obj, ref, [("energy", 3.0), ("torque", 1.0), ("dexterity", 2.0)])
    assert terms == {"energy": 1.5, "torque": 2.0, "dexterity": 0.5}
    with pytest.raises(ValueError, match="initial structure's rotation objective is 0.0"):
        weighted_terms(obj, {**ref, "rotation": 0.0}, [("rotation", 1.0)])
    g = objective_vector(obj, ref, 99.0, ("energy", "rotation", "torque"), 2.0)
    assert g.tolist() == [0.5 + 0.5, 0.5 + 0.5, 2.0 + 0.5]
    assert objective_vector({**obj, "fell": True}, ref, 7.5, ("energy", "torque"), 2.0).tolist() == [7.5, 7.5]
    r = _objectives(energy=250.0, rotation=0.4, torque=0.05)
    o = _objectives(energy=300.0, rotation=0.2, torque=0.06, dexterity=0.1)
    s = EvaluationSettings()
    names = tuple(n for n, _ in s.weights if n != "dexterity")
    vec = objective_vector(o.as_dict(), r.as_dict(), scenario_fitness(o, r, s), names, s.weight_map["dexterity"])
    assert vec.sum() - (len(names) - 1) * s.weight_map["dexterity"] * 0.1 == pytest.approx(
        scenario_fitness(o, r, s), rel=1e-14)
