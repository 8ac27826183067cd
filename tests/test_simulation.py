import json
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.morphology import PARAMETERS, Morphology, paper_optimum
from hexapod_gym.scenario import Scenario
from hexapod_gym.simulation import Simulation, simulate


def _walk_report(tr):
    commanded = tr.commanded_speed * (tr.measure_stop - tr.measure_start) * tr.dt
    return tr.displacement() / commanded


@pytest.mark.parametrize("slope", [0.0, 30.0, -30.0])
def test_initial_structure_walks_the_three_paper_scenarios(initial_traces, slope):
    tr = initial_traces[slope]
    assert tr.completed and not tr.warnings
    assert abs(_walk_report(tr) - 1.0) <= 0.15
    assert not tr.ik_failed[tr.window].any()
    # it walks straight: lateral drift below 1 cm over three cycles, heading kept within a degree
    assert abs(tr.position_slope[tr.measure_stop - 1, 1] - tr.position_slope[tr.measure_start, 1]) < 0.01
    assert np.degrees(np.abs(tr.rpy[tr.window]).max()) < 2.0
    # joints track their targets (RMS below one degree)
    assert np.degrees(tr.tracking_error_rms()).max() < 1.0


@pytest.mark.parametrize("slope", [0.0, 30.0, -30.0])
def test_paper_optimum_walks_the_three_paper_scenarios(slope):
    tr = simulate(paper_optimum(), Scenario(slope_deg=slope))
    assert tr.completed
    assert abs(_walk_report(tr) - 1.0) <= 0.15


def test_standing_robot_holds_on_30_degrees():
    """MuJoCo's soft friction lets a loaded foot creep inside the friction cone; the contact settings keep
    that creep of the initial structure standing on 30° below 1 mm/s (measured 0.49 mm/s; 2.3 mm/s with
    MuJoCo's impratio 10, 23 mm/s with its default 1)."""
    import mujoco

    sim = Simulation(Morphology(), Scenario(slope_deg=30.0))
    m, d = sim.model, sim.data
    d.ctrl[:] = sim.ctrl_plan[0]
    mujoco.mj_step(m, d, 1000)  # settle
    before = d.qpos[0:3].copy()
    mujoco.mj_step(m, d, 2000)
    creep = np.linalg.norm(d.qpos[0:3] - before) / 2.0
    assert creep < 1e-3


def test_same_inputs_same_trace_bit_for_bit():
    a = simulate(Morphology(body_height=0.1), Scenario(slope_deg=15), measured_cycles=1)
    b = simulate(Morphology(body_height=0.1), Scenario(slope_deg=15), measured_cycles=1)
    assert np.array_equal(a.qpos, b.qpos) and np.array_equal(a.actuator_force, b.actuator_force)


def test_same_trace_in_a_fresh_process():
    code = ("import hashlib, json; from hexapod_gym.simulation import simulate; "
            "from hexapod_gym.scenario import Scenario;"
            "tr = simulate({'body_height': 0.1}, Scenario(slope_deg=15), measured_cycles=1);"
            "print(json.dumps([hashlib.sha256(tr.qpos.tobytes()).hexdigest(), "
            "hashlib.sha256(tr.actuator_force.tobytes()).hexdigest()]))")
    out = [json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
           for _ in range(2)]
    tr = simulate({"body_height": 0.1}, Scenario(slope_deg=15), measured_cycles=1)
    import hashlib
    here = [hashlib.sha256(tr.qpos.tobytes()).hexdigest(), hashlib.sha256(tr.actuator_force.tobytes()).hexdigest()]
    assert out[0] == out[1] == here


def test_unreachable_design_simulates_and_counts_ik_failures():
    tr = simulate(Morphology(body_height=0.3), Scenario(), measured_cycles=1)
    assert tr.ik_failed.all()
    assert np.isfinite(tr.qpos).all()


def test_trace_frame_has_the_paper_outputs(initial_traces):
    tr = initial_traces[0.0]
    df = tr.to_frame()
    assert len(df) == tr.n_samples
    for col in ("time", "pos_x", "roll", "pitch", "yaw", "acc_z", "U_bat", "I_sum", "v_L1_diff_a", "i_R3_knee",
                "tau_L2_diff_b", "q_des_L1_lift", "q_L1_lift", "foot_force_R2", "ik_fail_L3", "quat_w"):
        assert col in df.columns
    w = tr.to_frame(window_only=True)
    assert len(w) == tr.measure_stop - tr.measure_start and w["measured"].all()


_LO = np.array([p.lower for p in PARAMETERS])
_HI = np.array([p.upper for p in PARAMETERS])


@settings(max_examples=8)
@given(u=st.lists(st.floats(0.0, 1.0), min_size=19, max_size=19), slope=st.sampled_from([0.0, 30.0, -30.0]))
def test_random_valid_morphologies_build_and_simulate(u, slope):
    m = Morphology.from_vector(_LO + np.array(u) * (_HI - _LO))
    tr = simulate(m, Scenario(slope_deg=slope), measured_cycles=1)
    assert tr.n_samples > 0
    assert np.isfinite(tr.qpos).all() and np.isfinite(tr.actuator_force).all()
    # the protocol ran to its end, or stopped early with a reason
    assert (tr.termination == "") == (tr.n_samples == tr.planned_stop)


def test_bad_settings_are_named():
    with pytest.raises(ValueError, match="driver 'x' is unknown"):
        simulate(None, driver="x")
    with pytest.raises(ValueError, match=r"measured_cycles must be an integer in \[1, inf\), got 0"):
        simulate(None, measured_cycles=0)
    with pytest.raises(ValueError, match="cycle_period_s must be a positive"):
        simulate(None, cycle_period_s=-1.0)


def test_scalar_rpy_matches_the_trace_convention():
    from hexapod_gym.trace import quat_to_rpy, rpy_of

    q = np.random.default_rng(3).normal(size=(50, 4))
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    assert np.allclose([rpy_of(*row) for row in q], quat_to_rpy(q), atol=1e-12)


def _run(sim: Simulation, push: np.ndarray | None = None, at: int = 0):
    while not sim.done:
        if push is not None and sim.periods_run == at:
            sim.data.xfrc_applied[sim.robot.torso_body] = push
        sim.advance()
    return sim.trace()


def test_rollout_and_python_stepping_give_the_same_run_bit_for_bit():
    """MuJoCo's rollout (the default) and a Python loop of mj_step: the same physics steps, warm starts included."""
    a = Simulation(paper_optimum(), Scenario(slope_deg=30.0), measured_cycles=1)
    b = Simulation(paper_optimum(), Scenario(slope_deg=30.0), measured_cycles=1)
    b.use_rollout = False
    ta, tb = _run(a), _run(b)
    for name in ("qpos", "qvel", "actuator_force", "actuator_velocity", "sensordata", "period_power",
                 "drive_voltage_limit"):
        assert np.array_equal(getattr(ta, name), getattr(tb, name)), name
    assert a.data.time == b.data.time


def test_applied_forces_act_on_the_robot():
    """A push through data.xfrc_applied (MuJoCo's rollout would clear it) moves the body sideways."""
    calm = _run(Simulation(None, Scenario(), measured_cycles=1))
    pushed = _run(Simulation(None, Scenario(), measured_cycles=1), push=np.array([0.0, 30.0, 0, 0, 0, 0]), at=100)
    lateral = pushed.position_slope[:, 1] - calm.position_slope[:, 1]
    assert np.array_equal(lateral[:100], np.zeros(100))  # identical before the push
    assert abs(lateral[-1]) > 0.003  # 30 N sideways from then on: millimetres off course (0 if it were dropped)


@pytest.mark.parametrize("gait,duty_factor", [("tripod", 1 / 2), ("ripple", 2 / 3), ("wave", 5 / 6)])
def test_each_gait_walks_flat_ground_at_least_90_percent_of_its_kinematic_advance(gait, duty_factor):
    """Every gait walks: each foot pushes the body one stride L back-to-front while it is on the ground, a
    fraction β (the duty factor) of the cycle, so an ideal walk advances L/β per cycle (tripod 2L, ripple 1.5L,
    wave 1.2L).  The initial structure (L = 40 mm, paper Table 2) covers at least 90 % of it in one measured
    cycle on flat ground (measured 97–99 %), and no more than 110 %."""
    tr = simulate(Morphology(), Scenario(gait=gait), measured_cycles=1)
    assert tr.completed
    ideal = 0.040 / duty_factor
    assert 0.9 * ideal <= tr.displacement() <= 1.1 * ideal


def test_the_public_read_api_shows_the_record_and_cannot_change_it():
    """``period_sensors``, ``drive_torques``, ``state_spec`` and ``drive_voltage_limit``: what an env reads of a
    running simulation, the same numbers as the finished trace, and read-only (a writer would corrupt the trace)."""
    sim = Simulation(None, Scenario(), measured_cycles=1)
    for _ in range(5):
        sim.advance()
    with pytest.raises(ValueError, match="read-only"):
        sim.period_sensors[0, 0] = 1.0
    with pytest.raises(ValueError, match="read-only"):
        sim.drive_torques[0, 0, 0] = 1.0
    tr = sim.trace()
    assert np.array_equal(sim.period_sensors[:5], tr.sensordata[:5])
    assert np.array_equal(sim.drive_torques[:5], tr.actuator_force[:5])
    assert sim.drive_torques.shape[1:] == (DEFAULT_CONSTANTS.simulation.substeps, 24)
    state = np.zeros(sim.state.shape[1])
    mujoco.mj_getState(sim.model, sim.data, state, sim.state_spec)
    assert np.array_equal(state, sim.state[4])
    # the drives' clamp for the next period: the battery's terminal voltage, U₀ − R·Ī of the last period
    i_last = np.abs(sim.drive_torques[4]).sum(axis=1) / DEFAULT_CONSTANTS.motor.output_torque_constant
    battery = DEFAULT_CONSTANTS.battery
    u_limit = battery.open_circuit_voltage - battery.internal_resistance_ohm * i_last.mean()
    assert sim.drive_voltage_limit == pytest.approx(u_limit, rel=1e-12)
    clamp = sim.drive_voltage_limit
    sim.advance()
    assert sim.trace().drive_voltage_limit[5] == clamp  # and the trace records it as period 5's clamp


def test_whole_floats_are_refused_where_an_integer_is_asked():
    """The one rule for numbers: 2.0 is not an integer (never rounded), wherever a count is asked."""
    import gymnasium as gym

    from hexapod_gym import EvaluationSettings
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.batch import BatchSimulation
    from hexapod_gym.simulation import Simulation

    with pytest.raises(ValueError, match=r"measured_cycles must be an integer in \[1, inf\), got float 2.0"):
        simulate(None, measured_cycles=2.0)
    with pytest.raises(ValueError, match=r"measured_cycles must be an integer in \[1, \d+\], got float 2.0"):
        EvaluationSettings(measured_cycles=2.0)
    assert type(EvaluationSettings(measured_cycles=np.int64(2)).measured_cycles) is int
    with pytest.raises(ValueError, match=r"threads must be an integer in \[1, inf\), got float 2.0"):
        BatchSimulation([Simulation(None, measured_cycles=1)], threads=2.0)
    with pytest.raises(ValueError, match=r"max_batch must be an integer in \[1, inf\), got float 4.0"):
        HexapodProblem(["flat"], max_batch=4.0)
    with pytest.raises(ValueError, match=r"num_envs must be an integer in \[1, inf\), got float 2.0"):
        gym.make_vec("Szabadka3-Flat-v0", num_envs=2.0, vectorization_mode="vector_entry_point")
