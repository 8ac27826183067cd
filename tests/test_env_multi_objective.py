"""The vector-reward environments: MO-Gymnasium's convention, episode sum = minus the objective vector."""

from __future__ import annotations

import gymnasium as gym
import numpy as np
import pytest

import hexapod_gym  # noqa: F401  (registers the ids)
from hexapod_gym.envs.multi_objective import MO_ENV_IDS
from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import paper_optimum
from hexapod_gym.scenario import Scenario

#: walks flat ground with IK failures (f_d ≈ 3.3 with one measured cycle)
UNREACHABLE = {"inner_trajectory_y_offset": 0.32, "body_height": 0.14}


def _episode(env, morphology):
    env.reset(seed=0, options={"morphology": morphology})
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    total = np.zeros(env.unwrapped.reward_dim)
    while True:
        _, r, terminated, truncated, info = env.step(zero)
        assert isinstance(r, np.ndarray) and env.unwrapped.reward_space.contains(r)
        total += r
        if terminated or truncated:
            return total, info


def test_every_named_scenario_has_a_vector_reward_id():
    assert "Szabadka3MO-Flat-v0" in MO_ENV_IDS and "Szabadka3MO-Uphill30-v0" in MO_ENV_IDS
    assert all(i in gym.registry for i in MO_ENV_IDS) and len(MO_ENV_IDS) == len(hexapod_gym.ENV_IDS)
    env = gym.make("Szabadka3MO-Downhill30-v0", measured_cycles=1)
    assert env.unwrapped.scenario.slope_deg == -30.0
    assert env.unwrapped.reward_space.shape == (3,) and env.unwrapped.reward_dim == 3
    env.close()


def test_episode_sum_is_minus_the_objective_vector():
    env = gym.make("Szabadka3MO-Flat-v0", measured_cycles=1)
    total, info = _episode(env, None)
    assert total == pytest.approx([-1.0, -1.0, -1.0], abs=1e-9)  # the initial structure: each Eq. 12 term is 1
    for design, ik in ((paper_optimum("two_step_second_120x40"), False), (UNREACHABLE, True)):
        total, info = _episode(env, design)
        # worked out independently: the objectives of hexapod_gym.evaluate, normalised by the initial structure's
        res = evaluate(design, [Scenario()], EvaluationSettings(measured_cycles=1))
        (name,) = res.objectives
        obj, ref = res.objectives[name], res.references[name]
        expected = [getattr(obj, o) / getattr(ref, o) + obj.dexterity for o in ("energy", "rotation", "torque")]
        assert not (obj.fell or obj.diverged or obj.no_progress) and (obj.dexterity > 0) == ik
        assert total == pytest.approx(-np.array(expected), rel=1e-9, abs=1e-9)
        assert info["objective_vector"] == pytest.approx(expected, rel=1e-12)
        # the per-step shares carried it all: the last step corrects rounding only
        assert np.all(np.abs(info["reward_vector_correction"]) <= 1e-9 * np.abs(info["objective_vector"]))
    env.close()


def test_a_failed_run_gets_its_penalty_on_every_objective_as_a_named_term():
    """A design that does not walk (3 mm stride uphill): g is the penalty on every objective, brought by
    ``reward_vector_penalty``; the correction stays rounding."""
    env = gym.make("Szabadka3MO-Uphill30-v0", measured_cycles=1)
    total, info = _episode(env, {"trajectory_length": 0.003})
    assert "no_progress" in info["flags"]
    assert info["objective_vector"] == pytest.approx([info["fitness"]] * 3, rel=1e-12)
    assert total == pytest.approx(-info["objective_vector"], rel=1e-12)
    assert np.all(info["reward_vector_penalty"] != 0)
    assert np.all(np.abs(info["reward_vector_correction"]) <= 1e-9 * np.abs(info["objective_vector"]))
    env.close()


def test_reward_and_weights_cannot_be_changed_and_objectives_are_checked():
    with pytest.raises(ValueError, match="does not take 'reward'"):
        gym.make("Szabadka3MO-Flat-v0", reward="dense")
    with pytest.raises(ValueError, match="objectives must be distinct names of"):
        gym.make("Szabadka3MO-v0", objectives=("energy", "vibration"))
    with pytest.raises(ValueError, match=r"Szabadka3MO-Flat-v0 fixes slope_deg; .*'Szabadka3MO-v0'"):
        gym.make("Szabadka3MO-Flat-v0", slope_deg=10)


def test_the_components_add_up_to_the_scalar_reward_but_for_the_dexterity_share():
    design = UNREACHABLE
    mo, scalar = gym.make("Szabadka3MO-Flat-v0", measured_cycles=1), gym.make("Szabadka3-Flat-v0", measured_cycles=1)
    mo.reset(seed=0, options={"morphology": design})
    scalar.reset(seed=0, options={"morphology": design})
    zero = np.zeros(24, np.float32)
    done, dexterity = False, 0.0
    while not done:
        _, vector, terminated, truncated, info = mo.step(zero)
        _, reward, *_ = scalar.step(zero)
        done = terminated or truncated
        if not done:
            dexterity += abs(info.get("reward_dexterity", 0.0))
            assert vector.sum() - 2 * info.get("reward_dexterity", 0.0) == pytest.approx(reward, abs=1e-12)
    assert dexterity > 0  # the IK share was there to count
    mo.close()
    scalar.close()
