"""A batch of simulations stepped together gives each member the trace it gets alone, bit for bit."""

import hashlib

import numpy as np
import pytest

from hexapod_gym.batch import BatchSimulation, simulate_batch
from hexapod_gym.morphology import Morphology
from hexapod_gym.objectives import objectives_from_trace
from hexapod_gym.scenario import Scenario
from hexapod_gym.simulation import Simulation, simulate

FLAT, UP30, DOWN30 = Scenario(), Scenario(slope_deg=30.0), Scenario(slope_deg=-30.0)
FALLS = Morphology(electronics_cog_z_offset=-0.05, body_height=0.07)  # the body starts in the ground
DIVERGES = Morphology(foot_spring_stiffness=1e9)  # ω·Δt ≈ 220: MuJoCo cannot integrate it
CASES = [(Morphology(), FLAT), (Morphology(body_height=0.095), UP30), (FALLS, FLAT),
         (Morphology(foot_damping=310.0, trajectory_length=0.047), DOWN30), (DIVERGES, FLAT),
         (Morphology(), DOWN30)]
NAN_MEMBER, NAN_PERIOD = 5, 40  # this member is sent a NaN set-point (MuJoCo warns BADCTRL): diverged


def _digest(trace) -> str:
    """A hash of everything a member's evaluation reads: state, drives, sensors, battery power, objectives."""
    h = hashlib.sha256()
    for a in (trace.qpos, trace.qvel, trace.actuator_force, trace.sensordata, trace.period_power,
              trace.drive_voltage_limit):
        h.update(np.ascontiguousarray(a).tobytes())
    obj = objectives_from_trace(trace).as_dict()
    h.update(repr(sorted((k, float(v).hex() if isinstance(v, float) else v) for k, v in obj.items())).encode())
    h.update(f"{trace.termination}|{sorted(trace.warnings.items())}".encode())
    return h.hexdigest()


def _nan_ctrl(sim):
    bad = sim.ctrl_plan[NAN_PERIOD].copy()
    bad[5] = np.nan
    return bad


def _alone():
    out = []
    for i, (m, sc) in enumerate(CASES):
        sim = Simulation(m, sc, measured_cycles=1)
        while not sim.done:
            sim.advance(_nan_ctrl(sim) if i == NAN_MEMBER and sim.periods_run == NAN_PERIOD else None)
        out.append(sim.trace())
    return out


@pytest.fixture(scope="module")
def alone():
    return _alone()


@pytest.mark.parametrize("threads", [1, 2])
def test_each_member_of_a_batch_gets_its_one_at_a_time_trace_bit_for_bit(alone, threads):
    sims = [Simulation(m, sc, measured_cycles=1) for m, sc in CASES]
    batch = BatchSimulation(sims, threads=threads)
    ended_early = {}
    while not batch.done:
        ctrls = [_nan_ctrl(s) if i == NAN_MEMBER and s.periods_run == NAN_PERIOD else None for i, s in enumerate(sims)]
        ran = batch.advance(ctrls)
        for i in ran:
            if sims[i].termination:
                ended_early.setdefault(i, sims[i].periods_run)
    traces = [s.trace() for s in sims]
    assert [t.termination for t in traces] == ["", "", "fall_contact", "", "diverged", "diverged"]
    assert "BADCTRL" in sims[NAN_MEMBER].error and traces[NAN_MEMBER].n_samples == NAN_PERIOD
    # the members that ended left the batch early; the others ran their whole protocol after that
    assert all(ended_early[i] < traces[0].n_samples // 2 for i in (2, 4, 5))
    assert [_digest(t) for t in traces] == [_digest(t) for t in alone]


def test_simulate_batch_equals_simulate_and_checks_its_members():
    cases = CASES[:2]
    got = simulate_batch(cases, threads=2, measured_cycles=1)
    want = [simulate(m, sc, measured_cycles=1) for m, sc in cases]
    assert [_digest(t) for t in got] == [_digest(t) for t in want]
    with pytest.raises(ValueError, match="threads must be an integer in"):
        BatchSimulation([Simulation(None, FLAT, measured_cycles=1)], threads=0)
    with pytest.raises(ValueError, match="at least one Simulation"):
        BatchSimulation([])


def test_hexapod_evaluate_batch_equals_evaluate_and_the_environments_fitness():
    """The batch path, the one-point path and the env's episode (``info["fitness"]``) score alike, bit for bit."""
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings
    from hexapod_gym.rollout import rollout
    from hexapod_gym.scenarios import GENERIC_ID

    settings = EvaluationSettings(measured_cycles=1)
    problem = HexapodProblem(["flat", "uphill30"], settings, parameters=["body_height", "foot_damping"],
                             max_batch=3)  # 2 points × 2 scenarios: two chunks, the second point split
    points = [problem.space.x0, np.array([0.095, 310.0])]
    batch = problem.evaluate_batch(points, threads=2)
    alone = [problem.evaluate(x) for x in points]
    assert [e.fitness.hex() for e in batch] == [e.fitness.hex() for e in alone]
    assert [e.objectives for e in batch] == [e.objectives for e in alone]
    assert [e.flags for e in batch] == [e.flags for e in alone]
    assert batch[0].fitness == 6.0  # the initial structure scores exactly 3 per scenario
    for x, ev in zip(points, batch):
        total = 0.0
        for ws in problem.scenarios:
            sc = ws.scenario
            _, info = rollout(GENERIC_ID, problem.morphology(x), slope_deg=sc.slope_deg, payload_kg=sc.payload_kg,
                              friction=sc.friction, gait=sc.gait, settings=settings)
            assert info["fitness"] == ev.objectives[f"{ws.name}.fitness"]
            assert tuple(f"{ws.name}:{f}" for f in info["flags"]) == tuple(
                f for f in ev.flags if f.startswith(ws.name + ":"))
            total += ws.weight * info["fitness"]
        assert total == ev.fitness

    class Tagged(HexapodProblem):  # redefines the batch: the one-point evaluate is its batch of one
        def evaluate_batch(self, points, *, threads=1):
            out = super().evaluate_batch(points, threads=threads)
            for ev in out:
                ev.objectives["tagged"] = float(len(points))
            return out

    tagged = Tagged(["flat", "uphill30"], settings, parameters=["body_height", "foot_damping"])
    assert problem.evaluates_batches and tagged.evaluates_batches
    got = [tagged.evaluate(x) for x in points]
    assert [e.objectives.pop("tagged") for e in got] == [1.0, 1.0]
    assert [e.fitness for e in got] == [e.fitness for e in batch]


def test_the_batch_follows_each_members_own_path_through_the_period():
    """The vectorised bookkeeping against one simulation at a time, where it branches per member: the PWM
    driver's battery current, set-points off the built-in plan and back on it (the ramp then starts from the
    last set-point applied), a push through ``data.xfrc_applied`` (that period stepped alone, from Python),
    ``use_rollout`` off, another member's constants, and a member reset in the middle of the run."""
    from dataclasses import replace

    from hexapod_gym.constants import DEFAULT_CONSTANTS

    weak = replace(DEFAULT_CONSTANTS, battery=replace(DEFAULT_CONSTANTS.battery, internal_resistance_ohm=0.5))
    specs = [dict(), dict(driver="pwm"), dict(), dict(), dict(constants=weak), dict()]
    bodies = [Morphology(), Morphology(body_height=0.095), Morphology(foot_damping=310.0), Morphology(),
              Morphology(trajectory_length=0.047), Morphology()]
    scenarios = [UP30, FLAT, DOWN30, FLAT, UP30, DOWN30]
    OFF, PUSH, RESET = range(20, 30), 60, 50  # member 2 off the plan; member 3 pushed; member 5 reset

    def drive(sims, step):
        k = {i: s.periods_run for i, s in enumerate(sims)}
        ctrls = [None] * len(sims)
        if k[2] in OFF:
            ctrls[2] = sims[2].ctrl_plan[k[2]] * 1.01
        if k[3] == PUSH:
            sims[3].data.xfrc_applied[sims[3].robot.torso_body] = [0.0, 20.0, 0, 0, 0, 0]
        elif k[3] == PUSH + 1:
            sims[3].data.xfrc_applied[:] = 0.0
        step(ctrls)
        if sims[5].periods_run == RESET and not getattr(sims[5], "_was_reset", False):
            sims[5].reset()
            sims[5]._was_reset = True

    def build():
        sims = [Simulation(m, sc, measured_cycles=1, **kw) for m, sc, kw in zip(bodies, scenarios, specs)]
        sims[4].use_rollout = False
        return sims

    alone = build()
    while not all(s.done for s in alone):
        drive(alone, lambda ctrls: [s.advance(c) for s, c in zip(alone, ctrls) if not s.done])
    sims = build()
    batch = BatchSimulation(sims, threads=1)
    while not batch.done:
        drive(sims, batch.advance)
    assert [_digest(s.trace()) for s in sims] == [_digest(s.trace()) for s in alone]
    assert [s.last_period_power() for s in sims] == [s.last_period_power() for s in alone]


def test_freed_memory_goes_back_to_the_system_after_a_batch(monkeypatch):
    """Memory a thread freed stays in its malloc arena until ``release_freed_memory`` (glibc's
    ``malloc_trim``) hands it back; a batch's ``run`` ends with it (a batched main job otherwise grew by
    0.4 GB over 1200 evaluations)."""
    import threading
    from pathlib import Path

    from hexapod_gym import batch

    calls = []
    monkeypatch.setattr(batch, "release_freed_memory", lambda: calls.append(1) or True)
    BatchSimulation([Simulation(m, sc, measured_cycles=1) for m, sc in CASES[:2]], threads=2).run()
    assert calls == [1]
    monkeypatch.undo()
    status = Path("/proc/self/status")
    if not batch.release_freed_memory() or not status.exists():
        pytest.skip("this C library has no malloc_trim, or this system no /proc")
    kept = []

    def allocate_and_free():  # 200 MB in 100 kB blocks (below the mmap threshold), each followed by a kept one
        blocks = []
        for _ in range(2000):
            blocks.append(np.ones(12_500))
            kept.append(np.ones(100))
        del blocks

    def resident() -> float:  # bytes
        line = next(x for x in status.read_text().splitlines() if x.startswith("VmRSS:"))
        return float(line.split()[1]) * 1024

    thread = threading.Thread(target=allocate_and_free)
    thread.start()
    thread.join()
    before = resident()
    assert batch.release_freed_memory()
    assert before - resident() > 100e6


def test_the_batch_and_the_executors_split_work_into_the_same_contiguous_shares():
    from hexapod_gym.batch import contiguous_bounds
    from optimizers.executors import _shares

    for n in range(1, 30):
        for k in range(1, n + 1):
            bounds = contiguous_bounds(n, k)
            sizes = np.diff(bounds)
            assert bounds[0] == 0 and bounds[-1] == n and sizes.min() >= 1 and sizes.max() - sizes.min() <= 1
            assert [len(s) for s in _shares(list(range(n)), k)] == sizes.tolist()
