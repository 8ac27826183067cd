"""Simulation speed: how close ``simulate`` gets to raw MuJoCo, and what one evaluation costs (SPEC §8).

Measured, for the same compiled model and the same trajectory (medians over ``--repeats``):

* ``raw_replay``: a bare loop ``d.ctrl[:] = u; mj_step(m, d)`` replaying, step for step, the motor
  set-points that ``simulate`` applied (so both integrate the identical trajectory);
* ``raw_held``: ``mj_step(m, d, 10)`` with each control period's set-point held (the "controls held"
  reference of the issue; a slightly different trajectory, since the set-points are not interpolated);
* ``simulate``: the library's loop (interpolated set-points, 1 kHz motor recording, battery update, fall
  and divergence checks, 100 Hz state recording);
* ``env_step``: the Gymnasium environment's ``step`` through one zero-action episode (the default env:
  fitness reward, the episode's ``Trace`` in the final ``info``), and ``env_step_with_frame``: the same
  episode plus building that trace's DataFrame once.  One env per scenario, reset before each episode and
  run once before the repeats (warm-up), as an RL or optimisation loop uses it; its ratio is to the raw
  replay on the env's own compiled model, measured just before and just after each episode (their mean);
* one model build (MjSpec + compile), one 3-scenario set (flat, Uphill30, Downhill30) of simulations,
  the peak resident memory of this process, and of a fresh process that evaluates the 3-scenario fitness
  through ``evaluate`` and through ``rollout`` (the env, which loads numba);
* evaluations per second of the 3-scenario problem (``optimizers.hexapod.HexapodProblem``) with 1 and 2
  worker processes and a 2-worker Dask ``LocalCluster`` (``--evaluations`` each; the same measurement as
  ``optimizer_throughput.py --problem hexapod``, which also covers memory and the store).

Run ``python benchmarks/simulation_speed.py`` (``--quick`` for a smoke run).  Writes
``benchmarks/results/simulation_speed.csv`` and prints a table.
"""

from __future__ import annotations

import argparse
import csv
import resource
import statistics
import sys
import time
from pathlib import Path

import mujoco
import numpy as np

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.model import build_model
from hexapod_gym.morphology import Morphology
from hexapod_gym.scenario import Scenario
from hexapod_gym.simulation import Simulation, simulate

RESULTS = Path(__file__).parent / "results"
PAPER_SET = (Scenario(slope_deg=0.0), Scenario(slope_deg=30.0), Scenario(slope_deg=-30.0))


def raw_replay_rate(sim: Simulation) -> float:
    controls = sim.ramp_plan.reshape(-1, sim.model.nu)  # the exact per-physics-step set-points of simulate
    sim.reset()
    m, d = sim.model, sim.data
    ctrl, step = d.ctrl, mujoco.mj_step
    t = time.perf_counter()
    for u in controls:
        ctrl[:] = u
        step(m, d)
    return len(controls) / (time.perf_counter() - t)


def raw_held_rate(sim: Simulation) -> float:
    sim.reset()
    m, d = sim.model, sim.data
    ns = sim.constants.simulation.substeps
    t = time.perf_counter()
    for u in sim.ctrl_plan:
        d.ctrl[:] = u
        mujoco.mj_step(m, d, ns)
    return len(sim.ctrl_plan) * ns / (time.perf_counter() - t)


def simulate_rate(sim: Simulation) -> float:
    sim.reset()
    t = time.perf_counter()
    sim.run()
    return sim.k * sim.constants.simulation.substeps / (time.perf_counter() - t)


def make_env(scenario: Scenario):
    """The default env of ``scenario`` (fitness reward, the episode's ``Trace`` in the final ``info``), reset
    and run once (warm-up), or ``None`` without Gymnasium."""
    try:
        import gymnasium as gym

        import hexapod_gym  # noqa: F401  (registers the ids)
    except ImportError:
        return None
    if "Szabadka3-v0" not in gym.registry:
        return None
    env = gym.make("Szabadka3-v0", slope_deg=scenario.slope_deg).unwrapped
    env_step_rate(env)
    return env


def env_step_rate(env) -> tuple[float, float]:
    """Physics steps per second of one zero-action episode through ``env.step``, and the same with the
    trace's DataFrame built once at the end (``info["trace"].to_frame()``, for a user who wants the table
    every episode)."""
    env.reset(seed=0)
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    n = 0
    t = time.perf_counter()
    done = False
    while not done:
        _, _, term, trunc, info = env.step(zero)
        n += 1
        done = term or trunc
    el = time.perf_counter() - t
    t = time.perf_counter()
    info["trace"].to_frame()
    frame = time.perf_counter() - t
    steps = n * env.constants.simulation.substeps
    return steps / el, steps / (el + frame)


#: What one fresh process holds at its peak: a 3-scenario fitness through ``simulate`` (``evaluate``), and
#: the same three scenarios as zero-action env episodes (``rollout``, the optimisers' path; it loads numba).
_RSS_PROBES = {
    "evaluate": "from hexapod_gym import evaluate; evaluate(None)",
    "rollout": "import hexapod_gym; [hexapod_gym.rollout(i) for i in "
               "('Szabadka3-Flat-v0', 'Szabadka3-Uphill30-v0', 'Szabadka3-Downhill30-v0')]",
}


def _fresh_process_rss(code: str) -> float:
    import subprocess

    # VmHWM, not ru_maxrss: a child's ru_maxrss starts from its parent's at the fork and survives the exec
    probe = code + "; print([l for l in open('/proc/self/status') if l.startswith('VmHWM')][0].split()[1])"
    out = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True, check=True).stdout
    return float(out.split()[-1]) / 1024


def _throughput_module():
    import importlib.util

    spec = importlib.util.spec_from_file_location("optimizer_throughput", Path(__file__).with_name("optimizer_throughput.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="2 repeats, for a smoke test")
    ap.add_argument("--out", type=Path, default=RESULTS / "simulation_speed.csv")
    ap.add_argument("--evaluations", type=int, default=24, help="evaluations per executor for the evals/s rows")
    args = ap.parse_args(argv)
    if args.evaluations < 8:
        ap.error(f"--evaluations must be at least 8 (got {args.evaluations}): the first 2 per worker are warm-up")
    repeats = 2 if args.quick else args.repeats

    rows = []

    def record(metric, values, unit):
        med = statistics.median(values)
        rows.append(dict(metric=metric, median=med, min=min(values), max=max(values), repeats=len(values), unit=unit))

    for scenario in PAPER_SET:
        sim = Simulation(Morphology(), scenario)
        tag = f"slope{scenario.slope_deg:+g}"
        replay, held, loop, env, env_frame, env_raw = [], [], [], [], [], []
        gym_env = make_env(scenario)
        for _ in range(repeats):
            replay.append(raw_replay_rate(sim))
            held.append(raw_held_rate(sim))
            loop.append(simulate_rate(sim))
            if gym_env is not None:
                # raw replay on the env's own compiled model, just before and just after its episode
                before = raw_replay_rate(gym_env.simulation)
                e = env_step_rate(gym_env)
                env_raw.append((before + raw_replay_rate(gym_env.simulation)) / 2)
                env.append(e[0])
                env_frame.append(e[1])
        if gym_env is not None:
            gym_env.close()
        record(f"raw_replay_steps_per_s[{tag}]", replay, "1/s")
        record(f"raw_held_steps_per_s[{tag}]", held, "1/s")
        record(f"simulate_steps_per_s[{tag}]", loop, "1/s")
        record(f"simulate_over_raw_replay[{tag}]", [a / b for a, b in zip(loop, replay)], "ratio")
        record(f"simulate_over_raw_held[{tag}]", [a / b for a, b in zip(loop, held)], "ratio")
        if env:
            record(f"env_step_steps_per_s[{tag}]", env, "1/s")
            record(f"raw_replay_env_model_steps_per_s[{tag}]", env_raw, "1/s")
            record(f"env_step_over_raw_replay[{tag}]", [a / b for a, b in zip(env, env_raw)], "ratio")
            record(f"env_step_with_frame_over_raw_replay[{tag}]", [a / b for a, b in zip(env_frame, env_raw)], "ratio")

    builds = []
    for _ in range(max(repeats, 5) * 4):
        t = time.perf_counter()
        build_model(Morphology(), Scenario(), DEFAULT_CONSTANTS)
        builds.append(time.perf_counter() - t)
    record("model_build_s", builds, "s")

    sets = []
    for _ in range(repeats):
        t = time.perf_counter()
        for scenario in PAPER_SET:
            simulate(Morphology(), scenario)
        sets.append(time.perf_counter() - t)
    record("three_scenario_set_s", sets, "s")
    rows.append(dict(metric="peak_rss_mb", median=resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024,
                     min="", max="", repeats=1, unit="MB"))
    for what, code in _RSS_PROBES.items():
        rows.append(dict(metric=f"peak_rss_mb[{what}]", median=_fresh_process_rss(code), min="", max="", repeats=1,
                         unit="MB"))

    from hexapod_gym.fitness import Settings
    from optimizers.hexapod import HexapodProblem

    throughput = _throughput_module().throughput
    if args.quick:  # flat ground, one measured cycle: exercises the path, not the paper problem's cost
        problem = HexapodProblem(["flat"], Settings(measured_cycles=1))
    else:
        problem = HexapodProblem()
    n_evals = 8 if args.quick else args.evaluations
    rates = {}
    for executor, workers in (("processes", 1), ("processes", 2), ("dask-local", 2)):
        rates[(executor, workers)] = throughput(problem, n_evals, executor, workers)["steady"]
        rows.append(dict(metric=f"evaluations_per_s[{executor}x{workers}]", median=rates[(executor, workers)],
                         min="", max="", repeats=n_evals, unit="1/s"))
    for key in (("processes", 2), ("dask-local", 2)):
        rows.append(dict(metric=f"speedup[{key[0]}x{key[1]}/processes x1]",
                         median=rates[key] / rates[("processes", 1)], min="", max="", repeats=1, unit="ratio"))

    args.out.parent.mkdir(parents=True, exist_ok=True)
    with open(args.out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    width = max(len(r["metric"]) for r in rows)
    print(f"{'metric':<{width}}  {'median':>12}  unit")
    for r in rows:
        print(f"{r['metric']:<{width}}  {r['median']:>12.4g}  {r['unit']}")
    print(f"written: {args.out}", file=sys.stderr)
    return rows


if __name__ == "__main__":
    main()
