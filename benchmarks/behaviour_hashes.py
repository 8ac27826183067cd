"""SHA-256 fingerprints of the package's observable behaviour, to show that a refactoring changed no bit.

``python benchmarks/behaviour_hashes.py --out before.json`` on one commit and ``--out after.json`` on
another; the two files must be equal (``cmp before.json after.json``).  Each entry hashes every number of
one result, bit for bit (arrays by dtype, shape and bytes; floats by their IEEE-754 bytes):

* ``trace/…``: the ``Trace`` arrays of ``simulate`` (several morphologies × scenarios, both drivers), of a
  ``BatchSimulation`` of the same cases on 1 and 2 threads, and of a ``Simulation`` stepped by hand (its own
  set-points, a push through ``qfrc_applied``);
* ``objectives/…`` and ``evaluate/…``: the objectives and ``evaluate`` under several settings (torque units,
  the PWM driver, weights, measured cycles, vibration and rotation conventions);
* ``env/…``: single-env episodes (residual and joint control, fitness and dense reward, seeded actions;
  observations, rewards, flags, infos and the final trace), the multi-objective env, ``rollout``;
* ``vector/…``: vector-env episodes with per-sub-env morphologies, seeded actions and autoreset;
* ``problem/…``: ``HexapodProblem.evaluate``/``evaluate_batch`` (1 and 2 threads), the multi-objective
  problem;
* ``validate``: a validation on a small grid;
* ``main_job``: a 60-evaluation main job (``RunConfig(budget=60, population=10, measured_cycles=1)``):
  its history without the timing columns and without the constraint columns (hashed apart, as
  ``main_job/constraints``, so that the history's own hash compares with a history recorded before there were
  constraint columns), and its summary without times, paths and versions.

``--quick``: a few of these (the test suite runs it).  Everything runs at one measured cycle except where
the default protocol is the point; the whole run takes a few minutes of CPU.
"""

from __future__ import annotations

import argparse
import dataclasses
import hashlib
import json
import sys
import tempfile
from pathlib import Path

import numpy as np


# ---------------------------------------------------------------------------------------------- hashing
def _feed(h, obj) -> None:
    """Feed ``obj`` into the hash ``h``: every number by its bits, containers in order (dicts by sorted key)."""
    import pandas as pd

    if obj is None:
        h.update(b"N")
    elif isinstance(obj, (bool, np.bool_)):
        h.update(b"B1" if obj else b"B0")
    elif isinstance(obj, (int, np.integer)):
        h.update(b"I" + str(int(obj)).encode())
    elif isinstance(obj, (float, np.floating)):
        h.update(b"F" + np.float64(obj).tobytes())
    elif isinstance(obj, str):
        h.update(b"S" + str(len(obj)).encode() + b":" + obj.encode())
    elif isinstance(obj, np.ndarray):
        a = np.ascontiguousarray(obj)
        h.update(b"A" + a.dtype.str.encode() + repr(a.shape).encode())
        if a.dtype.kind == "O":
            for v in a.ravel().tolist():
                _feed(h, v)
        else:
            h.update(a.tobytes())
    elif isinstance(obj, pd.DataFrame):
        h.update(b"DF")
        _feed(h, [str(c) for c in obj.columns])
        _feed(h, obj.index.to_numpy())
        for c in obj.columns:
            _feed(h, obj[c].to_numpy())
    elif isinstance(obj, dict):
        h.update(b"D" + str(len(obj)).encode())
        for k in sorted(obj, key=str):
            _feed(h, str(k))
            _feed(h, obj[k])
    elif isinstance(obj, (list, tuple)):
        h.update(b"L" + str(len(obj)).encode())
        for v in obj:
            _feed(h, v)
    elif dataclasses.is_dataclass(obj):
        h.update(b"C" + type(obj).__name__.encode())
        for f in dataclasses.fields(obj):
            _feed(h, f.name)
            _feed(h, getattr(obj, f.name))
    else:
        raise TypeError(f"cannot hash a {type(obj).__name__}")


def digest(obj) -> str:
    """The SHA-256 of ``obj``'s bits (see :func:`_feed`)."""
    h = hashlib.sha256()
    _feed(h, obj)
    return h.hexdigest()


def trace_digest(trace) -> str:
    """A ``Trace``'s arrays and fields (its morphology, scenario and constants by their own fields)."""
    return digest({f.name: getattr(trace, f.name) for f in dataclasses.fields(trace)})


# ---------------------------------------------------------------------------------------------- cases
def _designs():
    from hexapod_gym import Morphology, paper_optimum
    from hexapod_gym.morphology import PARAMETERS

    rng = np.random.default_rng(7)
    random = Morphology(**{p.name: float(rng.uniform(p.lower, p.upper)) for p in PARAMETERS})
    return {"initial": Morphology(), "paper_optimum": paper_optimum(), "random7": random}


def _scenarios():
    from hexapod_gym import Scenario

    return {"flat": Scenario(), "uphill30": Scenario(slope_deg=30.0), "downhill30_payload": Scenario(
        slope_deg=-30.0, payload_kg=1.0), "tripod_slippery": Scenario(slope_deg=10.0, friction=0.6, gait="tripod")}


def trace_hashes(out: dict, quick: bool) -> None:
    from hexapod_gym import BatchSimulation, Simulation, simulate

    designs, scenarios = _designs(), _scenarios()
    if quick:
        designs, scenarios = {"initial": designs["initial"]}, {"flat": scenarios["flat"]}
    cases = [(dn, d, sn, s) for dn, d in designs.items() for sn, s in scenarios.items()]
    for dn, d, sn, s in cases:
        out[f"trace/{dn}/{sn}"] = trace_digest(simulate(d, s, measured_cycles=1))
    if quick:
        return
    out["trace/initial/flat/default_protocol"] = trace_digest(simulate(designs["initial"], scenarios["flat"]))
    out["trace/random7/uphill30/pwm"] = trace_digest(simulate(designs["random7"], scenarios["uphill30"],
                                                              measured_cycles=1, driver="pwm"))
    for threads in (1, 2):
        sims = [Simulation(d, s, measured_cycles=1) for _, d, _, s in cases]
        traces = BatchSimulation(sims, threads=threads).run()
        out[f"trace/batch_threads{threads}"] = digest([trace_digest(t) for t in traces])
    # a simulation stepped by hand: its own set-points for some periods, a push through qfrc_applied
    sim = Simulation(designs["paper_optimum"], scenarios["uphill30"], measured_cycles=1)
    rng = np.random.default_rng(3)
    powers = []
    while not sim.done:
        k = sim.periods_run
        if 60 <= k < 80:
            targets = sim.planned_angles[k] + 0.05 * rng.standard_normal((6, 4))
            from hexapod_gym.simulation import joint_to_motor

            sim.advance(joint_to_motor(targets, sim.constants), targets)
        else:
            sim.data.qfrc_applied[0] = 3.0 if 100 <= k < 110 else 0.0
            sim.advance()
        powers.append(sim.last_period_power())
    out["trace/hand_stepped"] = digest([trace_digest(sim.trace()), powers, sim.drive_voltage_limit])
    # the same hand-stepping in a batch of two (the pushed member from Python, the other batched)
    a = Simulation(designs["paper_optimum"], scenarios["uphill30"], measured_cycles=1)
    b = Simulation(designs["random7"], scenarios["flat"], measured_cycles=1)
    batch = BatchSimulation([a, b])
    rng = np.random.default_rng(3)
    while not batch.done:
        k = a.periods_run
        ctrls, targets = [None, None], [None, None]
        if not a.done and 60 <= k < 80:
            from hexapod_gym.simulation import joint_to_motor

            targets[0] = a.planned_angles[k] + 0.05 * rng.standard_normal((6, 4))
            ctrls[0] = joint_to_motor(targets[0], a.constants)
        elif not a.done:
            a.data.qfrc_applied[0] = 3.0 if 100 <= k < 110 else 0.0
        batch.advance(ctrls, targets)
    out["trace/hand_stepped_batch"] = digest([trace_digest(a.trace()), trace_digest(b.trace())])


def evaluate_hashes(out: dict, quick: bool) -> None:
    from hexapod_gym import EvaluationSettings, Scenario, evaluate
    from hexapod_gym.fitness import reference_objectives

    designs = _designs()
    one = EvaluationSettings(measured_cycles=1)
    settings = {
        "cycles1": one,
        "torque_leg": EvaluationSettings(measured_cycles=1, torque_units="leg"),
        "pwm": EvaluationSettings(measured_cycles=1, driver="pwm"),
        "weights": EvaluationSettings(measured_cycles=1).with_weights(
            {"energy": 2.0, "vibration": 0.5, "mass": 1.0, "translation": 0.3}),
        "rms_nominal": EvaluationSettings(measured_cycles=1, vibration_kind="rms", rotation_reference="nominal"),
        "cycles2_penalties": EvaluationSettings(measured_cycles=2, fall_penalty=7.0, dexterity_penalty=3.0),
    }
    if quick:
        settings = {"cycles1": one}
    for sname, st in settings.items():
        for dn, d in designs.items():
            if quick and dn != "random7":
                continue
            r = evaluate(d, settings=st)
            out[f"evaluate/{sname}/{dn}"] = digest([{k: v.as_dict() for k, v in r.objectives.items()},
                                                    {k: v.as_dict() for k, v in r.references.items()},
                                                    r.fitness, r.multi_fitness, r.flags, r.qualified_flags])
    if quick:
        return
    from hexapod_gym.scenarios import scenario_set

    custom = scenario_set(["flat", "uphill30", "slope_deg=-20,payload_kg=1,weight=0.5"])
    r = evaluate(designs["paper_optimum"], scenarios=custom, settings=one, return_traces=True)
    out["evaluate/custom_set_traces"] = digest([{k: trace_digest(t) for k, t in r.traces.items()},
                                                r.to_frame(), r.flat_record()])
    out["objectives/reference_default"] = digest(reference_objectives(Scenario(), EvaluationSettings()).as_dict())
    out["evaluate/default_protocol/initial"] = digest(evaluate(designs["initial"]).multi_fitness)


def _episode(env, actions, seed, options=None) -> str:
    obs, info = env.reset(seed=seed, options=options)
    parts = [obs, info]
    for a in actions:
        obs, reward, terminated, truncated, info = env.step(a)
        info = dict(info)
        trace = info.pop("trace", None)
        parts.append([obs, reward, terminated, truncated, info,
                      None if trace is None else trace_digest(trace)])
        if terminated or truncated:
            break
    return digest(parts)


def env_hashes(out: dict, quick: bool) -> None:
    import gymnasium as gym

    from hexapod_gym import SzabadkaEnv, rollout

    designs = _designs()
    rng = np.random.default_rng(11)
    steps = 245  # one measured cycle's episode
    small = rng.uniform(-0.3, 0.3, (steps, 24)).astype(np.float32)
    zero = np.zeros((steps, 24), dtype=np.float32)
    env = SzabadkaEnv(slope_deg=30.0, measured_cycles=1)
    out["env/residual_fitness_zero"] = _episode(env, zero, 0)
    if quick:
        return
    out["env/residual_fitness_actions"] = _episode(env, small, 1, {"morphology": designs["random7"]})
    mixed = small.copy()
    mixed[::3] = 0.0
    out["env/residual_fitness_mixed_weights"] = _episode(
        SzabadkaEnv(measured_cycles=1, weights={"energy": 1.0, "vibration": 1.0, "torque": 0.5}), mixed, 2)
    env = SzabadkaEnv(slope_deg=-20.0, measured_cycles=1, reward="dense", reset_noise_scale=0.01)
    out["env/residual_dense_actions_noise"] = _episode(env, small, 3)
    env = SzabadkaEnv(measured_cycles=1, control="joint")
    lo, hi = env.action_space.low, env.action_space.high
    joint = (lo + (hi - lo) * rng.uniform(0.3, 0.7, (steps, 24))).astype(np.float32)
    out["env/joint_fitness"] = _episode(env, joint, 4)
    env = SzabadkaEnv(measured_cycles=1, control="joint", reward="dense")
    out["env/joint_dense"] = _episode(env, joint, 5, {"morphology": designs["paper_optimum"]})
    mo = gym.make("Szabadka3MO-Uphill30-v0", measured_cycles=1).unwrapped
    out["env/multi_objective"] = _episode(mo, small, 6)
    ret, info = rollout("Szabadka3-Downhill30-v0", designs["paper_optimum"], measured_cycles=1, keep_trace=True)
    info = dict(info)
    out["env/rollout"] = digest([ret, trace_digest(info.pop("trace")), info])


def vector_hashes(out: dict, quick: bool) -> None:
    from hexapod_gym.envs.vector import SzabadkaVectorEnv

    designs = list(_designs().values())
    rng = np.random.default_rng(13)
    for control, reward, threads in (("residual", "fitness", 1), ("residual", "dense", 2), ("joint", "fitness", 1)):
        if quick and control != "residual":
            continue
        venv = SzabadkaVectorEnv(3, threads=threads, slope_deg=15.0, measured_cycles=1, control=control,
                                 reward=reward)
        obs, infos = venv.reset(seed=5, options={"morphology": designs})
        parts = [obs, infos]
        space = venv.single_action_space
        for t in range(300):  # past the episode's end: autoreset
            if control == "residual":
                a = rng.uniform(-0.2, 0.2, (3, 24)).astype(np.float32)
                a[1] = 0.0  # one sub-env on the built-in gait
                if t % 4 == 0:
                    a[0] = 0.0
            else:
                a = (space.low + (space.high - space.low) * rng.uniform(0.35, 0.65, (3, 24))).astype(np.float32)
            obs, rewards, term, trunc, infos = venv.step(a)
            infos = dict(infos)
            traces = infos.pop("trace", None)
            trace_part = None if traces is None else [None if tr is None else trace_digest(tr)
                                                      for tr in traces.tolist()]
            parts.append([obs, rewards, term, trunc, infos, trace_part])
        out[f"vector/{control}_{reward}_threads{threads}"] = digest(parts)
        venv.close()
        if quick:
            return


def problem_hashes(out: dict, quick: bool) -> None:
    from hexapod_gym import EvaluationSettings
    from hexapod_gym.app.mo_problem import HexapodMOProblem
    from hexapod_gym.app.problem import HexapodProblem

    def evals(e):
        return [[v.fitness, v.objectives, v.flags, v.values] for v in e]

    settings = EvaluationSettings(measured_cycles=1)
    problem = HexapodProblem(settings=settings, max_batch=5)
    rng = np.random.default_rng(17)
    sp = problem.space
    points = [sp.x0] + [sp.lower + (sp.upper - sp.lower) * rng.uniform(size=sp.dim) for _ in range(3 if quick else 5)]
    out["problem/evaluate_x0"] = digest(evals([problem.evaluate(sp.x0)]))
    out["problem/evaluate_batch_threads1"] = digest(evals(problem.evaluate_batch(points)))
    if quick:
        return
    out["problem/evaluate_batch_threads2"] = digest(evals(problem.evaluate_batch(points, threads=2)))
    sub = HexapodProblem(["flat", "uphill30"], settings,
                         parameters=["body_height", "outer_femur_length", "trajectory_height"])
    sub_points = [sub.space.lower + (sub.space.upper - sub.space.lower) * rng.uniform(size=3) for _ in range(4)]
    out["problem/subset_batch"] = digest([evals(sub.evaluate_batch(sub_points, threads=2)), sub.describe()])
    mo = HexapodMOProblem(settings=settings)
    out["problem/mo_evaluate"] = digest(evals([mo.evaluate(points[1])]))
    out["problem/mo_batch_threads2"] = digest(evals(mo.evaluate_batch(points, threads=2)))
    mo3 = HexapodMOProblem(settings=settings, objectives=("energy", "mass", "cost_of_transport"))
    out["problem/mo_three_objectives"] = digest(evals(mo3.evaluate_batch(points[:3])))


def validate_hashes(out: dict, quick: bool) -> None:
    from hexapod_gym import EvaluationSettings, Scenario, paper_optimum
    from hexapod_gym.validation import validate

    grid = (Scenario(slope_deg=-20.0), Scenario(slope_deg=0.0, payload_kg=1.0), Scenario(slope_deg=20.0),
            Scenario(slope_deg=30.0, payload_kg=2.0))
    r = validate(paper_optimum(), scenarios=grid, settings=EvaluationSettings(measured_cycles=1))
    out["validate"] = digest([r.table, r.tests, r.fitted_slope_coefficient, r.compared])


def main_job_hashes(out: dict, quick: bool) -> None:
    from hexapod_gym.app.config import RunConfig
    from hexapod_gym.app.runs import run_optimization
    from optimizers.minimize import TIMING_COLUMNS

    try:
        from optimizers.minimize import FEASIBLE_COLUMN
    except ImportError:  # a version without constraint columns
        FEASIBLE_COLUMN = "feasible"

    with tempfile.TemporaryDirectory() as tmp:
        run_dir = Path(tmp) / "run"
        summary = run_optimization(RunConfig(budget=60, population=10, measured_cycles=1, figures=False,
                                             quiet=True, out=run_dir))
        import pandas as pd

        history = pd.read_csv(run_dir / "history.csv", index_col=0).drop(columns=list(TIMING_COLUMNS))
        config = json.loads((run_dir / "config.json").read_text())
    constraint_columns = [c for c in history.columns if ".g_" in c or c == FEASIBLE_COLUMN]
    if constraint_columns:
        out["main_job/constraints"] = digest(history[constraint_columns])
        history = history.drop(columns=constraint_columns)
    for key in ("run_dir", "wall_time_s", "versions", "finished"):
        summary.pop(key, None)
    out["main_job/history"] = digest(history)
    out["main_job/summary"] = digest(json.loads(json.dumps(summary, default=str)))
    out["main_job/config"] = digest(config)


PARTS = (trace_hashes, evaluate_hashes, env_hashes, vector_hashes, problem_hashes, validate_hashes, main_job_hashes)


def main(argv=None) -> dict:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--out", type=Path, help="write the hashes to this JSON file")
    parser.add_argument("--quick", action="store_true", help="a few of the hashes only (seconds, not minutes)")
    parser.add_argument("--only", nargs="*", default=None, help="run only these parts (e.g. trace vector)")
    args = parser.parse_args(argv)
    out: dict[str, str] = {}
    for part in PARTS:
        name = part.__name__.removesuffix("_hashes")
        if args.only is not None and name not in args.only:
            continue
        if args.quick and part in (validate_hashes, main_job_hashes):
            continue
        part(out, args.quick)
    text = json.dumps(out, indent=1, sort_keys=True)
    if args.out:
        args.out.write_text(text + "\n")
    print(text)
    return out


if __name__ == "__main__":
    sys.exit(main() and 0)
