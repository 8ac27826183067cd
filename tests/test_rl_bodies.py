"""Morphology-conditioned envs: the body in the observation, body samplers, their precedence, the body sets."""

import csv
import subprocess
import sys
from pathlib import Path

import gymnasium as gym
import numpy as np
import pytest

import hexapod_gym  # noqa: F401  (registers the ids)
from hexapod_gym.envs.bodies import (
    BODY_SETS,
    body_set,
    body_set_rows,
    draw_body_set,
    normalised_morphology,
    search_box,
    walk_record,
)
from hexapod_gym.morphology import PARAMETER_NAMES, Morphology

ENV_ID = "Szabadka3-Flat-v0"


def test_the_observed_morphology_is_the_body_mapped_from_the_search_box_to_minus_one_one():
    lo, hi = search_box()
    assert np.array_equal(normalised_morphology(Morphology.from_vector(lo)), -np.ones(19))
    assert np.allclose(normalised_morphology(Morphology.from_vector(hi)), np.ones(19))
    initial = normalised_morphology(None)  # three parameters of the initial structure lie outside the box
    outside = {PARAMETER_NAMES[i] for i in np.flatnonzero(np.abs(initial) > 1)}
    assert outside == set(Morphology().outside_search_limits()) and len(outside) == 3
    body = {"body_height": 0.08, "foot_damping": 300.0}
    plain = gym.make(ENV_ID, measured_cycles=1)
    seen = gym.make(ENV_ID, measured_cycles=1, observe_morphology=True)
    assert seen.observation_space.shape == (86,)
    a, _ = plain.reset(seed=0, options={"morphology": body})
    b, _ = seen.reset(seed=0, options={"morphology": body})
    assert np.array_equal(a, b[:67]) and np.array_equal(b[67:], normalised_morphology(body))
    for _ in range(3):
        a, ra, *_ = plain.step(np.full(24, 0.1, np.float32))
        b, rb, *_ = seen.step(np.full(24, 0.1, np.float32))
        assert np.array_equal(a, b[:67]) and ra == rb and np.array_equal(b[67:], normalised_morphology(body))
        assert seen.observation_space.contains(b)


def test_a_sampler_draws_a_body_per_reset_from_the_seed_and_an_explicit_body_wins():
    env = gym.make(ENV_ID, measured_cycles=1, morphology_sampler="uniform")
    _, first = env.reset(seed=3)
    _, second = env.reset()
    assert first["morphology"] != second["morphology"]
    lo, hi = search_box()
    for info in (first, second):
        v = Morphology.coerce(info["morphology"]).to_vector()
        assert np.all((lo <= v) & (v <= hi))
    assert env.reset(seed=3)[1]["morphology"] == first["morphology"]  # the same seed, the same bodies
    assert env.reset()[1]["morphology"] == second["morphology"]
    _, explicit = env.reset(options={"morphology": {"body_height": 0.09}})
    assert explicit["morphology"] == Morphology(body_height=0.09).to_dict()  # the option wins, for that reset only
    assert env.reset()[1]["morphology"] != explicit["morphology"]
    near = gym.make(ENV_ID, measured_cycles=1, morphology_sampler="near-initial")
    v, c = Morphology.coerce(near.reset(seed=0)[1]["morphology"]).to_vector(), Morphology().to_vector()
    assert np.all(np.abs(v - c) <= 0.1 * (hi - lo)) and not np.array_equal(v, c)
    bodies = [Morphology(body_height=0.08), Morphology(body_height=0.1)]
    picked = gym.make(ENV_ID, measured_cycles=1, morphology_sampler=lambda rng: bodies[rng.integers(2)])
    drawn = {picked.reset(seed=s)[1]["morphology"]["body_height"] for s in range(8)}
    assert drawn == {0.08, 0.1}


@pytest.mark.parametrize("kwargs, match", [
    (dict(morphology_sampler="gaussian"), r"morphology_sampler 'gaussian' is unknown; valid: 'uniform', 'near-init"),
    (dict(morphology_sampler=3), "morphology_sampler must be None, one of 'uniform', 'near-initial' or a callable"),
    (dict(observe_morphology=1), "observe_morphology must be True or False, got 1")])
def test_bad_morphology_arguments_are_refused_naming_them(kwargs, match):
    with pytest.raises(ValueError, match=match):
        gym.make(ENV_ID, **kwargs)


def test_a_sampler_that_returns_an_invalid_body_is_a_one_line_error():
    env = gym.make(ENV_ID, measured_cycles=1, morphology_sampler=lambda rng: {"body_height": -1.0})
    with pytest.raises(ValueError, match=r"morphology_sampler returned an invalid morphology: .*'body_height'"):
        env.reset(seed=0)


def test_the_shipped_body_sets_are_their_seeded_draws_and_their_walk_flags_are_measured():
    for name, (n, _) in BODY_SETS.items():
        bodies, rows = body_set(name), body_set_rows(name)
        assert len(bodies) == len(rows) == n and bodies == draw_body_set(name)
        assert 0 < len(body_set(name, walking_only=True)) < n  # some bodies cannot walk
    rows = body_set_rows("test")
    walking = next(i for i, r in enumerate(rows) if r["walks"] == "True")
    failing = next(i for i, r in enumerate(rows) if r["walks"] == "False")
    for i in (walking, failing):  # measured again: the same flags and return
        rec = walk_record(body_set("test")[i])
        assert str(rec["walks"]) == rows[i]["walks"] and rec["flags"] == rows[i]["flags"]
        assert f"{rec['flat_return']:.6f}" == rows[i]["flat_return"]
    with pytest.raises(ValueError, match="body set 'val' is unknown; valid: 'train', 'test'"):
        body_set("val")


def test_the_body_sets_command_writes_both_sets(tmp_path):
    """``benchmarks/rl_body_sets.py --quick``: the first three bodies of each set, as shipped, bit for bit."""
    script = Path(__file__).resolve().parents[1] / "benchmarks" / "rl_body_sets.py"
    done = subprocess.run([sys.executable, str(script), "--quick", "--out", str(tmp_path)], capture_output=True,
                          text=True, timeout=300)
    assert done.returncode == 0, done.stderr[-2000:]
    for name in BODY_SETS:
        rows = list(csv.DictReader((tmp_path / f"rl_bodies_{name}.csv").read_text().splitlines()))
        assert rows == body_set_rows(name)[:3]
