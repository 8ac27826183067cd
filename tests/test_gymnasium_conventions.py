"""Gymnasium conventions, call by call as Ant-v5 has them (or the documented difference), and MuJoCo's warnings."""

import copy
import pickle
import subprocess
import sys
import warnings

import gymnasium as gym
import mujoco
import numpy as np
import pytest

import hexapod_gym  # noqa: F401


def test_max_episode_steps_is_the_protocol_length_and_the_episode_ends_there():
    for env_id in hexapod_gym.ENV_IDS:
        steps = gym.spec(env_id).max_episode_steps
        assert steps is not None and steps == gym.make(env_id).unwrapped.episode_steps
    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1, max_episode_steps=-1)
    env.reset(seed=0)
    n, done = 0, False
    while not done:
        _, _, terminated, truncated, _ = env.step(np.zeros(24, np.float32))
        n, done = n + 1, terminated or truncated
    assert n == env.unwrapped.episode_steps and truncated


def test_a_longer_protocol_than_the_registered_limit_is_warned_about():
    limit = gym.spec("Szabadka3-Flat-v0").max_episode_steps
    with pytest.warns(UserWarning, match=rf"more than the id's max_episode_steps={limit}"):
        gym.make("Szabadka3-Flat-v0", measured_cycles=4)
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        gym.make("Szabadka3-Flat-v0", measured_cycles=1)  # shorter: the env truncates itself first


def test_unwrapped_model_and_data_are_the_current_simulation():
    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1)
    with pytest.raises(gym.error.ResetNeeded):
        _ = env.unwrapped.model
    env.reset(seed=0)
    u = env.unwrapped
    assert isinstance(u.model, mujoco.MjModel) and isinstance(u.data, mujoco.MjData)
    assert u.model is u.simulation.model and u.data is u.simulation.data
    first = u.model
    env.reset(options={"morphology": {"body_height": 0.1}})
    assert u.model is not first and u.model.nq == first.nq  # a new morphology, a new model


def test_depth_and_rgbd_rendering_with_camera_options():
    size = dict(width=64, height=48, measured_cycles=1)
    env = gym.make("Szabadka3-Flat-v0", render_mode="depth_array", **size)
    env.reset(seed=0)
    depth = env.render()
    assert depth.shape == (48, 64) and depth.dtype == np.float32 and np.ptp(depth) > 0
    env = gym.make("Szabadka3-Flat-v0", render_mode="rgbd_tuple", **size)
    env.reset(seed=0)
    rgb, depth = env.render()
    assert rgb.shape == (48, 64, 3) and depth.shape == (48, 64)
    track = gym.make("Szabadka3-Flat-v0", render_mode="rgb_array", camera_name="track", **size)
    free = gym.make("Szabadka3-Flat-v0", render_mode="rgb_array", camera_id=-1, **size)
    track.reset(seed=0)
    free.reset(seed=0)
    assert not np.array_equal(track.render(), free.render())
    with pytest.raises(ValueError, match="camera_name 'nope' is not a camera of the model; valid: \\['track'\\]"):
        gym.make("Szabadka3-Flat-v0", camera_name="nope").reset()
    with pytest.raises(ValueError, match="not both"):
        gym.make("Szabadka3-Flat-v0", camera_id=0, camera_name="track")


def test_pickle_and_deepcopy_after_reset_rebuild_the_env_with_its_morphology():
    env = gym.make("Szabadka3-Uphill30-v0", measured_cycles=1, reward="dense").unwrapped
    obs, _ = env.reset(seed=0, options={"morphology": {"body_height": 0.1}})
    env.step(np.zeros(24, np.float32))
    for clone in (pickle.loads(pickle.dumps(env)), copy.deepcopy(env)):
        assert clone.morphology == env.morphology and clone.scenario == env.scenario
        assert clone.settings == env.settings and clone.reward_mode == "dense"
        with pytest.raises(gym.error.ResetNeeded):  # the episode in progress is not carried over
            clone.step(np.zeros(24, np.float32))
        again, _ = clone.reset(seed=0)
        assert np.array_equal(again, obs)


def test_reset_noise_is_seeded_on_angles_and_speeds_and_off_by_default():
    def first_obs(seed, **kw):
        env = gym.make("Szabadka3-Flat-v0", measured_cycles=1, **kw)
        return env.reset(seed=seed)[0]

    a, b, a2 = (first_obs(s, reset_noise_scale=0.05) for s in (1, 2, 1))
    assert np.array_equal(a, a2) and not np.array_equal(a[11:35], b[11:35]) and not np.array_equal(a[35:59], b[35:59])
    base = first_obs(1)
    assert np.array_equal(base, first_obs(2))  # default 0: the protocol is deterministic
    assert np.abs(a[11:35] - base[11:35]).max() <= 0.05 + 1e-12  # uniform angle noise within ±scale
    assert np.abs(a[35:59]).max() > 0  # speeds start non-zero
    with pytest.raises(ValueError, match="reset_noise_scale"):
        gym.make("Szabadka3-Flat-v0", reset_noise_scale=True)


def test_mujoco_warnings_arrive_as_python_warnings_and_no_log_file_is_written(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    hexapod_gym.Simulation(None, measured_cycles=1)  # the first simulation routes MuJoCo's warnings
    model = mujoco.MjModel.from_xml_string("<mujoco><worldbody><body><freejoint/><geom size='.1'/></body>"
                                           "</worldbody></mujoco>")
    data = mujoco.MjData(model)
    data.qpos[0] = np.nan
    with pytest.warns(hexapod_gym.MujocoWarning, match="Nan, Inf or huge value in QPOS"):
        mujoco.mj_checkPos(model, data)
    with warnings.catch_warnings():  # an error filter must not make MuJoCo's C callback raise (that aborts)
        warnings.simplefilter("error")
        data = mujoco.MjData(model)
        data.qpos[0] = np.nan
        mujoco.mj_checkPos(model, data)
    assert data.warning[mujoco.mjtWarning.mjWARN_BADQPOS].number == 1
    assert not (tmp_path / "MUJOCO_LOG.TXT").exists()


def test_importing_the_package_only_registers_the_ids():
    """No warning handler and no gait plan at import: the ids are registered, nothing else is set up."""
    probe = ("import sys; calls = []; sys.setprofile(lambda frame, event, arg: calls.append(1) if event == 'call' "
             "and frame.f_code.co_name == 'plan_gait' else None); import mujoco, gymnasium as gym, hexapod_gym; "
             "sys.setprofile(None); "
             "print(mujoco.get_mju_user_warning() is None, calls == [], 'Szabadka3-Uphill30-v0' in gym.registry)")
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, timeout=300)
    assert out.returncode == 0, out.stderr
    assert out.stdout.split() == ["True", "True", "True"]
