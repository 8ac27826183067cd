"""Reliability of the simulation and evaluation: bad designs end flagged and finite, never raise."""

import json
import math
import subprocess
import sys

import mujoco
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from mujoco import batch as mj_batch

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings, reference_objectives
from hexapod_gym.morphology import Morphology, widened_box
from hexapod_gym.scenario import Scenario
from hexapod_gym.scenarios import PAPER_SET
from hexapod_gym.simulation import Simulation

ONE_CYCLE = EvaluationSettings(measured_cycles=1)
_WLO, _WHI = widened_box(0.5)


def _wide_morphology(u):
    return Morphology.from_vector(_WLO + np.asarray(u) * (_WHI - _WLO))


_WIDE = dict(u=st.lists(st.floats(0.0, 1.0), min_size=19, max_size=19), which=st.integers(0, 2))


@settings(max_examples=20, deadline=None)
@given(**_WIDE)
def test_random_wide_morphologies_never_raise_and_every_penalty_is_flagged(u, which):
    check_wide_morphology(u, which)


@pytest.mark.slow
@settings(max_examples=250, deadline=None)
@given(**_WIDE)
def test_many_random_wide_morphologies_never_raise_and_every_penalty_is_flagged(u, which):
    check_wide_morphology(u, which)


def check_wide_morphology(u, which):
    m = _wide_morphology(u)
    ws = PAPER_SET[which]
    res = evaluate(m, [ws], ONE_CYCLE, return_traces=True)
    flags, fitness, tr = res.flags[ws.name], res.fitness[ws.name], res.traces[ws.name]
    assert math.isfinite(res.multi_fitness)
    # the flags against the raw trace, not against the objectives they were made from
    assert ("fall" in flags) == tr.termination.startswith("fall")
    assert ("diverged" in flags) == (tr.termination == "diverged")
    assert ("ik_failure" in flags) == bool(tr.ik_failed[tr.measure_start:tr.measure_stop].any())
    if tr.termination == "":
        x = tr.position_slope[:, 0]
        walked = x[tr.measure_stop - 1] - x[tr.measure_start - 1]
        commanded = tr.commanded_speed * (tr.planned_stop - tr.measure_start) * tr.dt
        assert ("no_progress" in flags) == (walked < ONE_CYCLE.min_progress * commanded)
    # every penalty is flagged, and every flagged failure is penalised within its documented range
    failed = {"fall", "diverged", "no_progress"} & set(flags)
    if failed:
        assert ONE_CYCLE.fall_penalty <= fitness <= 2 * ONE_CYCLE.fall_penalty
    else:
        obj, ref = res.objectives[ws.name], reference_objectives(ws.scenario, ONE_CYCLE)
        eq12 = obj.energy / ref.energy + obj.rotation / ref.rotation + obj.torque / ref.torque + obj.dexterity
        assert np.all(np.isfinite(tr.qpos)) and fitness == pytest.approx(eq12, rel=1e-12)  # Eq. 12 as printed


def test_an_unstable_design_diverges_into_a_flagged_finite_penalty():
    # a 1e9 N/m foot spring on a 20 g foot cannot be integrated at the 0.5 ms step (ω·Δt ≈ 110)
    res = evaluate(Morphology(foot_spring_stiffness=1e9), [Scenario()], ONE_CYCLE)
    obj = res.objectives["flat"]
    assert obj.diverged and "diverged" in res.flags["flat"]
    assert res.fitness["flat"] == pytest.approx(ONE_CYCLE.fall_penalty * (2 - obj.completed_fraction))
    assert math.isfinite(res.multi_fitness)


def test_a_body_on_the_ground_is_a_flagged_fall():
    # electronics centred 5 cm below the body centre (its bottom 7.5 cm below), body 7 cm high: in the ground
    res = evaluate(Morphology(electronics_cog_z_offset=-0.05, body_height=0.07), [Scenario()], ONE_CYCLE)
    obj = res.objectives["flat"]
    assert obj.fell and "fall" in res.flags["flat"] and res.fitness["flat"] >= ONE_CYCLE.fall_penalty


def _fail_after(monkeypatch, periods, message=None, after=None):
    """Make MuJoCo's batched rollout (one call per control period) fail every simulation of the call with the
    engine error ``message`` (each keeps the state it had before the call, as MuJoCo's batch does), or run and
    then call ``after(batch)``, from call ``periods + 1`` on."""
    real = mj_batch.Batch.rollout
    calls = {"n": 0}

    def patched(self, nstep, *a, **kw):
        calls["n"] += 1
        if calls["n"] > periods and message is not None:
            monkeypatch.setattr(mj_batch.Batch, "error", lambda self, i: message)
            raise mj_batch.SimulationError(np.arange(self.nsim), message)
        out = real(self, nstep, *a, **kw)
        if calls["n"] > periods and after is not None:
            after(self)
        return out

    monkeypatch.setattr(mj_batch.Batch, "rollout", patched)


def test_a_mujoco_fatal_error_ends_the_run_as_diverged(monkeypatch):
    sim = Simulation(None, Scenario(), measured_cycles=1)
    _fail_after(monkeypatch, 50, "mj_stackAlloc: insufficient memory")
    tr = sim.run()
    assert tr.termination == "diverged" and "insufficient memory" in sim.error and tr.n_samples == 50
    assert np.isfinite(tr.qpos).all()


def test_a_mujoco_engine_error_and_dropped_contacts_end_the_run_as_diverged(monkeypatch):
    sim = Simulation(None, Scenario(), measured_cycles=1)
    _fail_after(monkeypatch, 30, "engine error: mj_stackAlloc: out of memory")
    tr = sim.run()
    assert tr.termination == "diverged" and "out of memory" in sim.error
    monkeypatch.undo()

    def drop_contacts(b):  # as MuJoCo does when its contact buffer overflows
        b.warning[:, int(mujoco.mjtWarning.mjWARN_CONTACTFULL), 1] = 1

    _fail_after(monkeypatch, 40, after=drop_contacts)
    sim = Simulation(None, Scenario(), measured_cycles=1)
    tr = sim.run()
    assert tr.termination == "diverged" and "arena full" in sim.error and tr.n_samples == 40
    assert tr.warnings == {"CONTACTFULL": 1}
    monkeypatch.undo()
    res_flags = evaluate(None, [Scenario()], ONE_CYCLE).flags  # and a normal run is not flagged
    assert res_flags["flat"] == ()


def test_python_stepping_fails_the_same_way(monkeypatch):
    """With applied forces (or use_rollout off) the period's steps run from Python: same failure handling."""
    sim = Simulation(None, Scenario(), measured_cycles=1)
    sim.use_rollout = False
    real, calls = mujoco.mj_step, {"n": 0}

    def failing(m, d, *a):
        calls["n"] += 1
        if calls["n"] > 30 * DEFAULT_CONSTANTS.simulation.substeps + 5:  # in the 31st period
            raise mujoco.FatalError("mj_stackAlloc: insufficient memory")
        return real(m, d, *a)

    monkeypatch.setattr(mujoco, "mj_step", failing)
    tr = sim.run()
    assert tr.termination == "diverged" and "insufficient memory" in sim.error and tr.n_samples == 30


def test_same_fitness_bit_for_bit_in_two_fresh_processes():
    code = ("from hexapod_gym.evaluate import evaluate; from hexapod_gym.fitness import EvaluationSettings;"
            "r = evaluate({'body_height': 0.095, 'foot_damping': 310.0},"
            " settings=EvaluationSettings(measured_cycles=1));"
            "import json; "
            "print(json.dumps({k: v.hex() for k, v in r.fitness.items()} | {'multi': r.multi_fitness.hex()}))")
    runs = [json.loads(subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True).stdout)
            for _ in range(2)]
    here = evaluate({"body_height": 0.095, "foot_damping": 310.0}, settings=ONE_CYCLE)
    assert runs[0] == runs[1] == {k: v.hex() for k, v in here.fitness.items()} | {"multi": here.multi_fitness.hex()}


def test_a_diverged_period_is_not_recorded(monkeypatch):
    sim = Simulation(None, Scenario(), measured_cycles=1)
    for _ in range(30):
        sim.advance()
    _fail_after(monkeypatch, 0, "boom")
    sim.advance()
    tr = sim.trace()
    assert tr.termination == "diverged" and tr.n_samples == 30 and len(tr.period_power) == 30
    assert np.all(np.abs(np.linalg.norm(tr.quaternion, axis=1) - 1) < 1e-9)  # every row is a real state


def test_a_period_that_mujoco_resets_is_flagged_and_dropped(monkeypatch):
    """MuJoCo's answer to a bad acceleration: a warning and a reset of the data (its clock restarts)."""
    sim = Simulation(None, Scenario(), measured_cycles=1)
    for _ in range(30):
        sim.advance()
    sim.data.qvel[6:] = 1e12  # the joints spin beyond any finite step: MuJoCo warns and resets
    sim.advance()
    tr = sim.trace()
    assert tr.termination == "diverged" and "unstable" in sim.error and tr.n_samples == 30
    assert set(tr.warnings) & {"BADQACC", "BADQVEL", "BADQPOS"}


def test_constants_refuse_periods_that_are_not_whole_steps():
    from dataclasses import replace


    with pytest.raises(ValueError, match="whole number of timesteps"):
        replace(DEFAULT_CONSTANTS.simulation, timestep=0.0015)
    with pytest.raises(ValueError, match="settle_s = 0.255 s must be a whole number of control periods"):
        replace(DEFAULT_CONSTANTS.simulation, settle_s=0.255)


def test_a_mujoco_warning_ends_the_run_the_same_way_on_both_stepping_paths():
    """MuJoCo's rollout stops at a warning; Python stepping goes on to the period's end: both drop the period
    and end the run as diverged, naming the warning."""
    traces = []
    for use_rollout in (True, False):
        sim = Simulation(None, Scenario(), measured_cycles=1)
        sim.use_rollout = use_rollout
        for _ in range(30):
            sim.advance()
        bad = sim.ctrl_plan[30].copy()
        bad[5] = np.nan  # MuJoCo warns BADCTRL (it zeroes the controls)
        sim.advance(bad)
        assert sim.termination == "diverged" and "BADCTRL" in sim.error and sim.periods_run == 30
        traces.append(sim.trace())
    a, b = traces
    assert set(a.warnings) == set(b.warnings) == {"BADCTRL"}
    for name in ("qpos", "qvel", "actuator_force", "period_power"):
        assert np.array_equal(getattr(a, name), getattr(b, name)), name


def test_a_simulation_refuses_to_be_copied():
    import copy

    sim = Simulation(None, Scenario(), measured_cycles=1)
    with pytest.raises(TypeError, match="cannot be copied or pickled"):
        copy.deepcopy(sim)
