"""The native vector env equals Gymnasium's SyncVectorEnv of single envs, bit for bit, across an autoreset."""

import gymnasium as gym
import numpy as np
import pytest

import hexapod_gym  # noqa: F401  (registers the ids)
from hexapod_gym.envs.vector import SzabadkaVectorEnv

ENV_ID = "Szabadka3-Uphill30-v0"
FALLS = {"electronics_cog_z_offset": -0.05, "body_height": 0.07}  # ends its episodes at once (terminated)
BODIES = [None, FALLS, {"body_height": 0.095, "foot_damping": 310.0}]
EPISODE_STEPS = gym.make(ENV_ID, measured_cycles=1).unwrapped.episode_steps  # the one-cycle protocol's length


def test_the_vector_env_steps_like_single_envs_through_an_episode_and_an_autoreset():
    native = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", measured_cycles=1,
                          threads=2)
    assert isinstance(native, SzabadkaVectorEnv)
    assert native.metadata["autoreset_mode"] == gym.vector.AutoresetMode.NEXT_STEP
    sync = gym.vector.SyncVectorEnv([lambda m=m: gym.make(ENV_ID, morphology=m, measured_cycles=1) for m in BODIES])
    assert native.observation_space == sync.observation_space and native.action_space == sync.action_space
    obs_n, info_n = native.reset(seed=5, options={"morphology": BODIES})
    obs_s, info_s = sync.reset(seed=5)
    assert np.array_equal(obs_n, obs_s) and info_n.keys() == info_s.keys()
    rng = np.random.default_rng(0)
    ended = np.zeros(3, int)
    for step in range(EPISODE_STEPS + 5):  # the protocol's steps, its autoreset and a few steps of the next episode
        actions = rng.uniform(-0.1, 0.1, native.action_space.shape).astype(np.float32)
        actions[:, :] *= step % 3 != 0  # every third step the built-in gait exactly (its fast path)
        got, want = native.step(actions), sync.step(actions)
        for a, b in zip(got[:4], want[:4]):
            assert a.dtype == b.dtype and np.array_equal(a, b), step
        assert got[4].keys() == want[4].keys()
        if "fitness" in want[4]:
            assert np.array_equal(got[4]["fitness"], want[4]["fitness"]) and np.array_equal(
                got[4]["_fitness"], want[4]["_fitness"])
        ended += got[2] | got[3]
    assert ended[0] == 1 and ended[2] == 1 and ended[1] > 100  # the falling body fell and was reset again and again
    native.close()
    sync.close()


def test_the_vector_env_checks_its_arguments():
    env = SzabadkaVectorEnv(2, measured_cycles=1)
    with pytest.raises(gym.error.ResetNeeded):
        env.step(np.zeros((2, 24), np.float32))
    with pytest.raises(ValueError, match="list of num_envs=2 morphologies"):
        env.reset(options={"morphology": {"body_height": 0.09}})
    obs, _ = env.reset(seed=0)
    # the checks of Gymnasium's env_checker that apply to a vector env: spaces, seeding, no reused buffers
    assert env.observation_space.contains(obs) and obs.shape == (2, 67)
    again, _ = env.reset(seed=0)
    assert np.array_equal(obs, again) and obs is not again
    step = env.step(np.zeros((2, 24), np.float32))
    assert step[0] is not env.step(np.zeros((2, 24), np.float32))[0] and step[1].dtype == np.float64
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"actions must have shape \(2, 24\)"):
        env.step(np.zeros(24, np.float32))
    with pytest.raises(ValueError, match="num_envs must be an integer"):
        SzabadkaVectorEnv(0)


def test_make_vec_passes_the_ids_time_limit_and_a_shorter_one_is_refused():
    envs = gym.make_vec("Szabadka3-Flat-v0", num_envs=2, vectorization_mode="vector_entry_point")
    envs.close()
    with pytest.raises(ValueError, match="max_episode_steps=10 would cut"):
        gym.make_vec("Szabadka3-Flat-v0", num_envs=2, vectorization_mode="vector_entry_point", max_episode_steps=10)


def test_joint_control_and_the_action_checks_match_the_single_env():
    """The vector env checks and converts all its sub-envs' actions at once: with ``control="joint"`` it steps
    like single envs bit for bit, and it refuses what the single env refuses, with the same message."""
    kwargs = dict(measured_cycles=1, control="joint")
    native = SzabadkaVectorEnv(2, scenario_id=ENV_ID, **kwargs)
    sync = gym.vector.SyncVectorEnv([lambda m=m: gym.make(ENV_ID, morphology=m, **kwargs) for m in BODIES[::2]])
    native.reset(seed=1, options={"morphology": BODIES[::2]})
    sync.reset(seed=1)
    single = gym.make(ENV_ID, **kwargs).unwrapped
    single.reset(seed=1)
    for step in range(30):
        sims = [e.unwrapped.simulation for e in sync.envs]
        desired = np.stack([sim.planned_angles[sim.periods_run] for sim in sims])
        actions = desired.reshape(2, 24).astype(np.float32)
        got, want = native.step(actions), sync.step(actions)
        for a, b in zip(got[:4], want[:4]):
            assert np.array_equal(a, b), step
    lo = single.action_space.low
    for bad, message in ((np.full(24, np.nan), "action must be finite"),
                         (lo - 1.0, "action outside the action space"),
                         (np.zeros(24, bool), "action must be 24 real numbers")):
        with pytest.raises(ValueError) as one:
            single.step(bad)
        with pytest.raises(ValueError) as many:
            native.step(np.stack([lo, bad]).astype(bad.dtype))
        assert str(many.value) == str(one.value) and message in str(one.value)
    native.close()
    sync.close()


def test_a_refused_reset_leaves_every_sub_env_as_it_was():
    """A bad body at sub-env k is refused before sub-envs 0 … k−1 are rebuilt: all keep their bodies and step on."""
    venv = SzabadkaVectorEnv(3, slope_deg=30.0, measured_cycles=1)
    venv.reset(seed=1, options={"morphology": BODIES})
    before = [env.morphology for env in venv.envs]
    sims = [env.simulation for env in venv.envs]
    bad = [{"body_height": 0.11}, {"body_height": 0.12}, {"body_height": -1.0}]
    with pytest.raises(ValueError, match=r"options\['morphology'\]\[2\]: .*body_height"):
        venv.reset(options={"morphology": bad})
    assert [env.morphology for env in venv.envs] == before and [env.simulation for env in venv.envs] == sims
    obs, *_ = venv.step(np.zeros(venv.action_space.shape, np.float32))  # the batch still holds all three
    assert obs.shape == (3, 67) and all(env.simulation.periods_run == 1 for env in venv.envs)


@pytest.mark.parametrize("seed, error, match", [
    (True, TypeError, "seed must be None, an int or a list"), (1.5, TypeError, "seed must be None, an int or a list"),
    ("7", TypeError, "seed must be None, an int or a list"), ([1, 2], ValueError, "seed must be .* got 2 seeds"),
    ([1, None, 2.0], TypeError, r"seed\[2\] must be None or a non-negative integer"),
    ([0, -1, 2], ValueError, r"seed\[1\] must be None or a non-negative integer"),
    (-3, ValueError, "seed must be None, an int or a list")])
def test_bad_seeds_are_refused_naming_seed(seed, error, match):
    venv = SzabadkaVectorEnv(3, measured_cycles=1)
    with pytest.raises(error, match=match):
        venv.reset(seed=seed)
    for env in venv.envs:  # nothing was built
        with pytest.raises(gym.error.ResetNeeded):
            _ = env.simulation


def assert_same_infos(got, want, where=""):
    """Gymnasium vector infos equal key for key, value for value (nested dicts, object arrays of arrays)."""
    assert got.keys() == want.keys(), (where, sorted(got.keys() ^ want.keys()))
    for key, a in got.items():
        b = want[key]
        if isinstance(b, dict):
            assert_same_infos(a, b, f"{where}/{key}")
        elif b.dtype == object:
            assert a.dtype == object and len(a) == len(b), (where, key)
            for x, y in zip(a, b):
                assert (x is None and y is None) or _same(np.asarray(x), np.asarray(y)), (where, key)
        else:
            assert a.dtype == b.dtype and _same(a, b), (where, key)


def _same(a, b) -> bool:
    return np.array_equal(a, b, equal_nan=a.dtype.kind == "f" and b.dtype.kind == "f")


@pytest.mark.parametrize("mode", list(gym.vector.AutoresetMode))
def test_every_autoreset_mode_steps_like_sync_vector_env(mode):
    """NEXT_STEP, SAME_STEP and DISABLED: observations, rewards, terminations, truncations and infos (the final
    observation and info of SAME_STEP included) equal SyncVectorEnv's of the same envs, step for step, across
    resets (one body falls at once, again and again; the others end their one-cycle episode)."""
    kwargs = dict(measured_cycles=1, trace_in_info=False)
    native = gym.make_vec(ENV_ID, num_envs=3, vectorization_mode="vector_entry_point", autoreset_mode=mode,
                          **kwargs)
    assert native.metadata["autoreset_mode"] == mode
    sync = gym.vector.SyncVectorEnv([lambda m=m: gym.make(ENV_ID, morphology=m, **kwargs) for m in BODIES],
                                    autoreset_mode=mode)
    got, want = native.reset(seed=7, options={"morphology": BODIES}), sync.reset(seed=7)
    assert np.array_equal(got[0], want[0])
    assert_same_infos(got[1], want[1])
    rng = np.random.default_rng(1)
    ended = np.zeros(3, int)
    for step in range(EPISODE_STEPS + 5):
        actions = rng.uniform(-0.1, 0.1, native.action_space.shape).astype(np.float32)
        got, want = native.step(actions), sync.step(actions)
        for a, b in zip(got[:4], want[:4]):
            assert a.dtype == b.dtype and np.array_equal(a, b), step
        assert_same_infos(got[4], want[4], f"step {step}")
        done = got[2] | got[3]
        ended += done
        if mode == gym.vector.AutoresetMode.SAME_STEP and done.any():
            assert got[4]["_final_obs"].tolist() == done.tolist()
        if mode == gym.vector.AutoresetMode.DISABLED and done.any():
            with pytest.raises(gym.error.ResetNeeded, match=r"sub-env\(s\) \[.*\] have ended.*reset_mask"):
                native.step(actions)
            got, want = native.reset(options={"reset_mask": done}), sync.reset(options={"reset_mask": done})
            assert np.array_equal(got[0], want[0])
            assert_same_infos(got[1], want[1], f"reset at {step}")
    assert ended[0] == 1 and ended[2] == 1 and ended[1] > 100
    native.close()
    sync.close()


def test_a_body_sampler_draws_per_sub_env_from_the_reset_seed_as_sync_vector_env_does():
    """Each sub-env draws its own body at every reset (autoresets too) from its generator, seeded by reset(seed):
    the same bodies, observations and rewards as SyncVectorEnv's, and the same again for the same seed."""
    kwargs = dict(measured_cycles=1, trace_in_info=False, morphology_sampler="uniform", observe_morphology=True)
    native = gym.make_vec(ENV_ID, num_envs=2, vectorization_mode="vector_entry_point", **kwargs)
    sync = gym.vector.SyncVectorEnv([lambda: gym.make(ENV_ID, **kwargs) for _ in range(2)])
    assert native.single_observation_space.shape == (86,) == sync.single_observation_space.shape
    first, _ = native.reset(seed=11)
    assert np.array_equal(first, sync.reset(seed=11)[0])
    assert not np.array_equal(first[0, 67:], first[1, 67:])  # two sub-envs, two bodies
    bodies = [set() for _ in range(2)]
    for step in range(EPISODE_STEPS + 2):
        got, want = native.step(np.zeros((2, 24), np.float32)), sync.step(np.zeros((2, 24), np.float32))
        for a, b in zip(got[:4], want[:4]):
            assert np.array_equal(a, b), step
        for i in range(2):
            bodies[i].add(tuple(got[0][i, 67:]))
    assert all(len(b) == 2 for b in bodies)  # every sub-env ended its episode and drew a new body
    assert np.array_equal(native.reset(seed=11)[0], first)
    native.close()
    sync.close()


def test_autoreset_mode_and_reset_mask_are_checked():
    with pytest.raises(ValueError, match=r"autoreset_mode must be an AutoresetMode or one of .*'SAME_STEP'"):
        SzabadkaVectorEnv(2, autoreset_mode="sometimes")
    venv = SzabadkaVectorEnv(2, measured_cycles=1, autoreset_mode="DISABLED")
    for bad in ([True, False], np.array([1, 0]), np.zeros(3, bool), np.zeros(2, bool)):
        with pytest.raises(ValueError, match=r"options\['reset_mask'\] must be a numpy bool array of shape \(2,\)"):
            venv.reset(options={"reset_mask": bad})
