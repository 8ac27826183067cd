"""Simulation speed: how close ``simulate`` gets to raw MuJoCo, and what one evaluation costs.

Measured, for the same compiled model and the same trajectory (medians over ``--repeats``):

* ``raw_replay``: a bare loop ``d.ctrl[:] = u; mj_step(m, d)`` replaying, step for step, the motor
  set-points that ``simulate`` applied (so both integrate the identical trajectory);
* ``raw_held``: ``mj_step(m, d, substeps)`` with each control period's set-point held (20 steps of 0.5 ms; a
  slightly different trajectory, since the set-points are not interpolated);
* ``simulate``: the library's loop (interpolated set-points, physics-rate motor recording, battery update, fall
  and divergence checks, 100 Hz state recording);
* ``env_step``: the Gymnasium environment's ``step`` through one zero-action episode (the default env:
  fitness reward, the episode's ``Trace`` in the final ``info``), and ``env_step_with_frame``: the same
  episode plus building that trace's DataFrame once.  One env per scenario, reset before each episode and
  run once before the repeats (warm-up), as an RL or optimisation loop uses it; its ratio is to the raw
  replay on the env's own compiled model, measured just before and just after each episode (their mean);
* one model build (MjSpec + compile), one 3-scenario set (flat, Uphill30, Downhill30) of simulations,
  the peak resident memory of this process, and of a fresh process that evaluates the 3-scenario fitness
  through ``evaluate`` and through ``rollout`` (the env, which loads numba);
* evaluations per second of the 3-scenario problem (``hexapod_gym.app.problem.HexapodProblem``) with 1 and 2
  worker processes and a 2-worker Dask ``LocalCluster`` (``--evaluations`` each; the same measurement as
  ``optimizer_throughput.py --problem hexapod``, which also covers memory and the store).

With ``--batch`` (instead of the rows above; ``--quick`` runs both, small), side by side in one run, each
configuration in a fresh process (``benchmarks/batch_probes.py``; peak memory = VmHWM of the process plus
its worker processes):

* evaluations per second of one 40-member generation of the 3-scenario problem: ``serial`` (one point
  after another; its three scenarios one batch), ``serial-env`` (one point after another through the
  environments, the path before batching), ``processes x2`` and ``dask-local x2`` (one share of the
  generation per worker), ``batched x1`` and ``x2`` (the generation as one ``evaluate_batch`` on 1 or 2
  threads: every point × scenario stepped together), and whether all gave the same fitnesses bit for bit;
* the limit: MuJoCo's raw threaded rollout of the same models with the recorded controls on 1 and 2 threads
  (no Python between control periods), as physics steps per second and as evaluations per second;
* vector env physics steps per second over a zero-action episode of ``Szabadka3-Uphill30-v0`` with N = 8
  and 40 random morphologies, the median of ``VECTOR_EPISODES`` episodes: ``SyncVectorEnv``,
  ``AsyncVectorEnv`` (one process per sub-env, N = 8 only: 40 processes would hold ≈ 10 GB) and the native
  ``SzabadkaVectorEnv`` on 1 and 2 threads, with the raw rollout of the native env's models and controls
  after each of its episodes (its ratio: the median of the episodes' ratios);
* the ratios the targets name (batched/limit, batched x1/serial, batched x2/processes x2, memory).

Run ``python benchmarks/simulation_speed.py`` (``--quick`` for a smoke run, ``--batch`` for the batch
rows).  Writes ``benchmarks/results/simulation_speed.csv`` and prints a table.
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
    return sim.periods_run * sim.constants.simulation.substeps / (time.perf_counter() - t)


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

    spec = importlib.util.spec_from_file_location("optimizer_throughput",
                                                  Path(__file__).with_name("optimizer_throughput.py"))
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def _probe(**spec) -> dict:
    import json
    import subprocess

    out = subprocess.run([sys.executable, str(Path(__file__).with_name("batch_probes.py")), json.dumps(spec)],
                         capture_output=True, text=True)
    if out.returncode:
        raise RuntimeError(f"probe {spec} failed:\n{out.stderr[-2000:]}")
    return json.loads(out.stdout.strip().splitlines()[-1])


#: episodes per vector-env probe (one is ≈ 1.5 s at N = 8: alone, its rate varies by ± 10 % even on an idle host)
VECTOR_EPISODES = 5


def batch_rows(quick: bool) -> list[dict]:
    """The ``--batch`` rows (see the module docstring); ``quick``: a smoke run of each probe kind, with only
    the serial, 2-process and 2-thread rows (each probe is a fresh process: a few seconds each)."""
    points, sizes, steps = (4, (2,), 30) if quick else (40, (8, 40), None)
    episodes = 1 if quick else VECTOR_EPISODES
    rows = []

    def row(metric, value, unit, repeats=1):
        rows.append(dict(metric=metric, median=value, min="", max="", repeats=repeats, unit=unit))

    tag = f"generation{points}"
    gen = {}
    executors = (("serial", 1), ("processes", 2), ("batched", 1), ("batched", 2), ("serial-env", 1),
                 ("dask-local", 2))
    for executor, n in [executors[i] for i in (0, 1, 3)] if quick else executors:
        gen[(executor, n)] = r = _probe(probe="generation", executor=executor, n=n, points=points, quick=quick)
        row(f"evaluations_per_s[{tag}:{executor}x{n}]", r["evaluations_per_s"], "1/s")
        row(f"peak_rss_mb[{tag}:{executor}x{n}]", r["rss_total_mb"], "MB")
    row(f"identical_fitness[{tag}:all executors]", float(len({tuple(r["fitness"]) for r in gen.values()}) == 1),
        "bool")
    lim = _probe(probe="limit", points=points, quick=quick)
    per_eval = lim["steps"] / points  # physics steps of one evaluation (all its scenarios)
    for t in (1, 2):
        row(f"raw_rollout_steps_per_s[{tag}:threads{t}]", lim[f"raw_steps_per_s_{t}"], "1/s")
        row(f"limit_evaluations_per_s[{tag}:threads{t}]", lim[f"raw_steps_per_s_{t}"] / per_eval, "1/s")
    b2 = gen[("batched", 2)]["evaluations_per_s"]
    row(f"ratio[{tag}:batchedx2/limit threads2]", b2 * per_eval / lim["raw_steps_per_s_2"], "ratio")
    if ("batched", 1) in gen:
        b1 = gen[("batched", 1)]["evaluations_per_s"]
        row(f"ratio[{tag}:batchedx1/limit threads1]", b1 * per_eval / lim["raw_steps_per_s_1"], "ratio")
        row(f"ratio[{tag}:batchedx1/serial]", b1 / gen[("serial", 1)]["evaluations_per_s"], "ratio")
        row(f"ratio[{tag}:batchedx1/serial-env]", b1 / gen[("serial-env", 1)]["evaluations_per_s"], "ratio")
    row(f"ratio[{tag}:batchedx2/processesx2]", b2 / gen[("processes", 2)]["evaluations_per_s"], "ratio")
    row(f"ratio[{tag}:rss batchedx2/processesx2]",
        gen[("batched", 2)]["rss_total_mb"] / gen[("processes", 2)]["rss_total_mb"], "ratio")
    row(f"raw_rollout_threads2_over_threads1[{tag}]", lim["raw_steps_per_s_2"] / lim["raw_steps_per_s_1"], "ratio")

    for n in sizes:
        vec = {}
        for impl, threads in (("sync", 1), ("async", 1), ("native", 1), ("native", 2)):
            if impl == "async" and n > 8 or quick and (impl, threads) != ("native", 2):
                continue
            vec[(impl, threads)] = r = _probe(probe="vector", impl=impl, n=n, threads=threads, steps=steps,
                                              repeats=episodes)
            name = f"{impl}x{threads}" if impl == "native" else impl
            row(f"vector_steps_per_s[N{n}:{name}]", r["steps_per_s"], "1/s", episodes)
            row(f"peak_rss_mb[vector N{n}:{name}]", r["rss_total_mb"], "MB")
        native = vec[("native", 2)]
        row(f"raw_rollout_steps_per_s[vector N{n}:threads2]", native["raw_steps_per_s_2"], "1/s", episodes)
        # the median of each episode's ratio to the raw rollout run right after it
        row(f"ratio[vector N{n}:nativex2/raw threads2]", native["ratio_to_raw_2"], "ratio", episodes)
        if ("sync", 1) in vec:
            row(f"ratio[vector N{n}:nativex2/sync]", native["steps_per_s"] / vec[("sync", 1)]["steps_per_s"], "ratio")
        if ("async", 1) in vec:
            row(f"ratio[vector N{n}:nativex2/async]", native["steps_per_s"] / vec[("async", 1)]["steps_per_s"], "ratio")
            row(f"ratio[vector N{n}:rss nativex2/async]", native["rss_total_mb"] / vec[("async", 1)]["rss_total_mb"],
                "ratio")
    return rows


def _write(rows: list[dict], out: Path) -> None:
    out.parent.mkdir(parents=True, exist_ok=True)
    with open(out, "w", newline="") as f:
        w = csv.DictWriter(f, fieldnames=list(rows[0]))
        w.writeheader()
        w.writerows(rows)
    width = max(len(r["metric"]) for r in rows)
    print(f"{'metric':<{width}}  {'median':>12}  unit")
    for r in rows:
        print(f"{r['metric']:<{width}}  {r['median']:>12.4g}  {r['unit']}")
    print(f"written: {out}", file=sys.stderr)


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--repeats", type=int, default=7)
    ap.add_argument("--quick", action="store_true", help="2 repeats, for a smoke test")
    ap.add_argument("--out", type=Path, default=RESULTS / "simulation_speed.csv")
    ap.add_argument("--evaluations", type=int, default=32, help="evaluations per executor for the evals/s rows "
                    "(at least 32: two PSO generations of 16, the steady state is timed after the first)")
    ap.add_argument("--batch", action="store_true", help="only the batch rows (batched evaluation, vector envs)")
    args = ap.parse_args(argv)
    if args.evaluations < 32:
        ap.error(f"--evaluations must be at least 32 (two generations of popsize 16: the steady state is timed "
                 f"after the first), got {args.evaluations}")
    if args.batch and not args.quick:
        rows = batch_rows(quick=False)
        _write(rows, args.out)
        return rows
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

    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings

    throughput = _throughput_module().throughput
    if args.quick:  # flat ground, one measured cycle: exercises the path, not the paper problem's cost
        problem = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1))
    else:
        problem = HexapodProblem()
    # quick: two generations of 4 (the steady state after the first, as in the full rows)
    n_evals, popsize = (8, 4) if args.quick else (args.evaluations, 16)
    rates = {}
    for executor, workers in (("processes", 1), ("processes", 2), ("dask-local", 2)):
        rates[(executor, workers)] = throughput(problem, n_evals, executor, workers, popsize)["steady"]
        rows.append(dict(metric=f"evaluations_per_s[{executor}x{workers}]", median=rates[(executor, workers)],
                         min="", max="", repeats=n_evals, unit="1/s"))
    for key in (("processes", 2), ("dask-local", 2)):
        rows.append(dict(metric=f"speedup[{key[0]}x{key[1]}/processes x1]",
                         median=rates[key] / rates[("processes", 1)], min="", max="", repeats=1, unit="ratio"))

    if args.quick:
        rows.extend(batch_rows(quick=True))
    _write(rows, args.out)
    return rows


if __name__ == "__main__":
    main()
