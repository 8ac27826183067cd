import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from hypothesis import given, settings, strategies as st

import hexapod_gym
from hexapod_gym.envs import ENV_IDS, SzabadkaEnv
from hexapod_gym.evaluate import evaluate
from hexapod_gym.morphology import PARAMETERS, Morphology, paper_optimum
from hexapod_gym.scenario import Scenario
from hexapod_gym.trace import Trace

ZERO = np.zeros(24, dtype=np.float32)


def run_episode(env, action=ZERO, **reset_kw):
    obs, _ = env.reset(**reset_kw)
    observations, total = [obs], 0.0
    while True:
        obs, r, term, trunc, info = env.step(action)
        observations.append(obs)
        total += r
        if term or trunc:
            return total, info, np.array(observations)


@pytest.mark.parametrize("env_id", ENV_IDS)
def test_check_env_passes_for_every_registered_id(env_id):
    from hexapod_gym.scenarios import GENERIC_ID, scenario_by_id

    # through the registered entry point (check_env wants the unwrapped env)
    env = gym.make(env_id, render_mode="rgb_array", width=64, height=48, measured_cycles=1).unwrapped
    assert isinstance(env, SzabadkaEnv)
    assert env.scenario == (Scenario() if env_id == GENERIC_ID else scenario_by_id(env_id).scenario)
    env.spec = None  # else check_env re-makes it with render_mode="human", which needs a display here
    check_env(env)
    env.close()


def test_a_named_id_refuses_to_be_another_scenario():
    with pytest.raises(ValueError, match=r"Szabadka3-Flat-v0 fixes slope_deg; .*Szabadka3-v0"):
        gym.make("Szabadka3-Flat-v0", slope_deg=30)
    env = gym.make("Szabadka3-Uphill30-v0", friction=0.8)  # friction is not in the name: allowed
    assert env.unwrapped.scenario == Scenario(slope_deg=30, friction=0.8)


def test_ids_reachable_without_import_prefix():
    env = gym.make("hexapod_gym:Szabadka3-Downhill15-v0")
    assert env.unwrapped.scenario == Scenario(slope_deg=-15)
    generic = gym.make("Szabadka3-v0", slope_deg=10, payload_kg=0.5, friction=0.8, gait="tripod")
    assert generic.unwrapped.scenario == Scenario(slope_deg=10, payload_kg=0.5, friction=0.8, gait="tripod")


@pytest.mark.parametrize("env_id,name", [("Szabadka3-Flat-v0", "flat"), ("Szabadka3-Uphill30-v0", "uphill30")])
def test_zero_action_return_is_minus_fitness_of_evaluate(env_id, name):
    """Zero action: the episode return is −fitness of ``evaluate`` for the same morphology and scenario."""
    for morph in (Morphology(), paper_optimum()):
        ret, info = hexapod_gym.rollout(env_id, morph)
        res = evaluate(morph, [name])
        assert ret == pytest.approx(-res.fitness[name], rel=1e-9)
        assert info["fitness"] == res.fitness[name]
    ret0, info0 = hexapod_gym.rollout(env_id, None, keep_trace=True)
    assert "trace" not in info and info0["trace"].n_samples == info0["trace"].planned_stop


_LO = np.array([p.lower for p in PARAMETERS])
_HI = np.array([p.upper for p in PARAMETERS])


@settings(max_examples=2)
@given(u=st.lists(st.floats(0.0, 1.0), min_size=19, max_size=19))
def test_zero_action_return_is_minus_fitness_for_random_morphologies(u):
    """The env's episode is the same simulation as ``evaluate``'s for any morphology of the search box (the
    return's last correction is bounded to rounding in test_running_fitness.py, so this is not by construction)."""
    m = Morphology.from_vector(_LO + np.array(u) * (_HI - _LO))
    ret, info = hexapod_gym.rollout("Szabadka3-Downhill30-v0", m)
    res = evaluate(m, ["downhill30"])
    assert ret == pytest.approx(-res.fitness["downhill30"], rel=1e-9)
    assert np.isfinite(ret)


def test_reset_with_a_new_morphology_rebuilds_and_resetting_back_restores_the_episode():
    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1)
    r0, _, obs0 = run_episode(env, seed=3, options={"morphology": Morphology()})
    m0 = env.unwrapped.simulation.model
    mass0 = env.unwrapped.simulation.robot.total_mass
    other = {"outer_femur_length": 0.175, "inner_leg_y_distance": 0.13}
    r1, _, obs1 = run_episode(env, seed=3, options={"morphology": other})
    model1 = env.unwrapped.simulation.model
    assert env.unwrapped.simulation.robot.total_mass != mass0
    np.testing.assert_allclose(model1.body("L1_tibia").pos, [0, 0.175, 0])
    assert model1 is not m0 and r1 != r0
    # without options the morphology stays
    r1b, _, obs1b = run_episode(env, seed=3)
    assert np.array_equal(obs1, obs1b) and r1b == r1
    r2, _, obs2 = run_episode(env, seed=3, options={"morphology": np.asarray(Morphology().to_vector())})
    assert r2 == r0 and np.array_equal(obs2, obs0)


def test_bad_morphology_raises_the_same_clear_error():
    env = gym.make("Szabadka3-Flat-v0")
    with pytest.raises(ValueError, match=r"unknown morphology parameter\(s\) 'femur'"):
        env.reset(options={"morphology": {"femur": 0.1}})
    with pytest.raises(ValueError, match="'body_height' must be finite"):
        env.reset(options={"morphology": {"body_height": float("nan")}})
    with pytest.raises(ValueError, match="unknown reset option"):
        env.reset(options={"morph": {}})


def test_two_envs_with_the_same_seed_give_identical_observations():
    a = gym.make("Szabadka3-Uphill15-v0", measured_cycles=1, reset_noise_scale=0.02)
    b = gym.make("Szabadka3-Uphill15-v0", measured_cycles=1, reset_noise_scale=0.02)
    rng = np.random.default_rng(0)
    acts = rng.uniform(-0.3, 0.3, (60, 24)).astype(np.float32)
    oa, _ = a.reset(seed=11)
    ob, _ = b.reset(seed=11)
    assert np.array_equal(oa, ob)
    for act in acts:
        oa, ra, *_ = a.step(act)
        ob, rb, *_ = b.step(act)
        assert np.array_equal(oa, ob) and ra == rb
    oc, _ = a.reset(seed=12)
    assert not np.array_equal(oc, b.reset(seed=11)[0])  # the seed drives the reset noise


def test_async_vector_env_steps():
    envs = gym.make_vec("Szabadka3-Flat-v0", num_envs=2, vectorization_mode="async",
                        vector_kwargs={"context": "spawn"}, measured_cycles=1)
    obs, _ = envs.reset(seed=0)
    assert obs.shape == (2, 67)
    for _ in range(5):
        obs, rew, term, trunc, _ = envs.step(np.zeros((2, 24), np.float32))
    assert obs.shape == (2, 67) and rew.shape == (2,)
    envs.close()


def test_rgb_rendering_gives_non_constant_frames_of_the_requested_size():
    env = gym.make("Szabadka3-Uphill30-v0", render_mode="rgb_array", width=96, height=64)
    env.reset(seed=0)
    frames = []
    for _ in range(40):
        env.step(ZERO)
        frames.append(env.render())
    env.close()
    assert frames[0].shape == (64, 96, 3) and frames[0].dtype == np.uint8
    assert frames[-1].std() > 5  # a picture, not a blank
    assert np.abs(frames[-1].astype(int) - frames[0].astype(int)).mean() > 0.1  # it moves


def test_record_video_writes_a_playable_file(tmp_path):
    import imageio.v3 as iio
    from gymnasium.wrappers import RecordVideo

    env = RecordVideo(gym.make("Szabadka3-Flat-v0", render_mode="rgb_array", width=96, height=64, measured_cycles=1),
                      str(tmp_path / "videos"), episode_trigger=lambda e: True, disable_logger=True)
    env.reset(seed=0)
    for _ in range(30):
        env.step(ZERO)
    env.close()
    files = list((tmp_path / "videos").glob("*.mp4"))
    assert len(files) == 1
    frames = iio.imread(files[0], index=None)
    assert frames.shape[0] >= 30 and frames.shape[1:3] == (64, 96)


def test_human_mode_without_display_fails_clearly(monkeypatch):
    monkeypatch.delenv("DISPLAY", raising=False)
    monkeypatch.delenv("WAYLAND_DISPLAY", raising=False)
    env = gym.make("Szabadka3-Flat-v0", render_mode="human")
    with pytest.raises(RuntimeError, match="needs a display"):
        env.reset()
        env.step(ZERO)


def test_joint_control_follows_direct_targets():
    env = gym.make("Szabadka3-Flat-v0", control="joint", measured_cycles=1)
    env.reset(seed=0)
    sim = env.unwrapped.simulation
    stand = sim.planned_angles[0].ravel().astype(np.float32)  # hold the first gait pose: the robot stands
    total, info, obs = run_episode(env, action=stand, seed=0)
    assert np.isfinite(total)
    assert abs(info["objectives"]["displacement"]) < 0.01  # standing, not walking
    np.testing.assert_allclose(obs[-1][11:35], stand, atol=np.radians(2))
    with pytest.raises(ValueError, match="outside the action space"):
        env.reset()
        env.step(np.full(24, 5.0, np.float32))


def test_bad_actions_raise_clear_errors():
    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1)
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"24 real numbers .*got shape \(23,\)"):
        env.step(np.zeros(23, np.float32))
    with pytest.raises(ValueError, match=r"24 real numbers .*<U1"):
        env.step(["a"] * 24)
    bad = np.zeros(24, np.float32)
    bad[3] = np.nan
    with pytest.raises(ValueError, match="must be finite"):
        env.step(bad)
    obs, *_ = env.step([0] * 24)  # a list of ints is the zero action
    assert obs.shape == (67,) and env.unwrapped.simulation.periods_run == 1


def test_dense_reward_forward_terms_add_up_to_the_distance_walked_over_the_commanded_one():
    """Each step's forward term is Δx/(v_cmd·Δt), so their sum times v_cmd·Δt is the body's displacement along
    the walking direction, read here from MuJoCo's state; past the warm-up it walks at about the commanded speed,
    and standing still earns no energy or rotation bonus (those terms are ≤ 0)."""
    env = gym.make("Szabadka3-Flat-v0", reward="dense", measured_cycles=1)
    env.reset(seed=0)
    sim = env.unwrapped.simulation
    x0 = float(sim.data.qpos[0:3] @ sim.robot.walk_dir)
    forward = []
    for _ in range(150):
        _, r, term, trunc, info = env.step(ZERO)
        forward.append(info["reward_forward"])
        assert info["reward_energy"] <= 0 and info["reward_rotation"] <= 0 and info["reward_fall"] == 0
    walked = float(sim.data.qpos[0:3] @ sim.robot.walk_dir) - x0
    assert sum(forward) * sim.plan.commanded_speed * env.unwrapped.dt == pytest.approx(walked, rel=1e-9)
    assert np.mean(forward[60:]) == pytest.approx(1.0, abs=0.25)  # walks at about the commanded speed
    with pytest.raises(ValueError, match="reward 'sparse' is unknown"):
        gym.make("Szabadka3-Flat-v0", reward="sparse")


def test_final_info_carries_objectives_fitness_and_trace():
    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1)
    total, info, _ = run_episode(env, seed=0)
    assert set(info["objectives"]) >= {"energy", "rotation", "torque", "dexterity"}
    assert total == pytest.approx(-info["fitness"], rel=1e-9)
    tr = info["trace"]
    assert isinstance(tr, Trace) and tr.n_samples == env.unwrapped.simulation.periods_run
    snapshot = {name: getattr(tr, name).copy() for name in ("qpos", "actuator_force", "period_power", "sensordata")}
    run_episode(env, seed=1, options={"morphology": paper_optimum()})  # the next episode leaves it as it was
    for name, before in snapshot.items():
        assert np.array_equal(getattr(tr, name), before), name
    frame = tr.to_frame()
    assert len(frame) == tr.n_samples and "U_bat" in frame.columns
    assert "samples" in repr(tr) and len(repr(tr)) < 200
    assert "reward_correction" in info


def test_residual_actions_are_what_the_trace_records_as_desired():
    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1)
    env.reset(seed=0)
    sim = env.unwrapped.simulation
    act = np.zeros(24, np.float32)
    act[2] = 0.5  # L1 lift +0.1 rad
    for _ in range(30):
        env.step(act)
    tr = env.unwrapped.episode_trace()
    np.testing.assert_allclose(tr.desired_angles[:30, 0, 2] - sim.planned_angles[:30, 0, 2], 0.1, atol=1e-7)


def test_rollout_refuses_what_it_cannot_do():
    with pytest.raises(ValueError, match="does not take 'control'"):
        hexapod_gym.rollout("Szabadka3-Flat-v0", None, control="joint")
    with pytest.raises(ValueError, match="use keep_trace=True"):
        hexapod_gym.rollout("Szabadka3-Flat-v0", None, trace_in_info=True)


def test_observation_is_the_documented_state():
    """Each block of the observation against the state it documents, computed independently of the env."""
    import mujoco

    env = gym.make("Szabadka3-Uphill30-v0", measured_cycles=1).unwrapped
    env.reset(seed=0)
    for _ in range(60):  # into the gait: moving, some feet lifted
        obs, *_ = env.step(ZERO)
    sim = env.simulation
    d, r = sim.data, sim.robot
    rot = np.zeros(9)
    mujoco.mju_quat2Mat(rot, r.torso_quat0)
    slope_frame = rot.reshape(3, 3)  # columns: along the slope, lateral, normal (world)
    assert obs[0] == pytest.approx(float(d.qpos[0:3] @ r.ground_normal), abs=1e-12)
    conj, rel = np.zeros(4), np.zeros(4)
    mujoco.mju_negQuat(conj, r.torso_quat0)
    mujoco.mju_mulQuat(rel, conj, d.qpos[3:7])
    np.testing.assert_allclose(obs[1:5], rel, atol=1e-12)
    np.testing.assert_allclose(obs[5:8], slope_frame.T @ d.qvel[0:3], atol=1e-12)
    assert obs[5] > 0.02  # walking up the slope
    np.testing.assert_array_equal(obs[8:11], d.qvel[3:6])
    tr = env.episode_trace()
    np.testing.assert_allclose(obs[11:35], tr.actual_angles[-1].ravel(), atol=1e-12)
    np.testing.assert_array_equal(obs[35:59], d.qvel[r.qvel_joints.ravel()])
    touch = d.sensordata[r.sensor_foot_touch] > 0
    np.testing.assert_array_equal(obs[59:65], touch)
    assert 0 < touch.sum() < 6
    phase = sim.plan.time[sim.periods_run - 1] / env.constants.simulation.cycle_period_s
    np.testing.assert_allclose(obs[65:67], [np.sin(2 * np.pi * phase), np.cos(2 * np.pi * phase)], atol=1e-12)
