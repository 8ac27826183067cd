"""Probes of ``simulation_speed.py --batch``, each run in a fresh process so that its peak memory is its own.

``python benchmarks/batch_probes.py '{"probe": …, …}'`` prints one JSON line: the probe's rate and the peak
resident memory (VmHWM) of the process plus that of each of its child processes (workers), in MB.

Probes:

* ``generation``: evaluations per second of one generation of ``points`` random points (seed 0, uniform in
  the search box) of the 3-scenario problem (``HexapodProblem()``; ``quick``: flat ground, one measured
  cycle) on an executor: ``serial`` (one point after another, ``Backend.run``; each point's scenarios are
  one batch of three), ``serial-env`` (one point after another through the environments' episodes, the
  path before batching), ``processes`` and
  ``dask-local`` (``n`` workers, one share each), ``batched`` (one ``evaluate_batch`` on ``n`` threads).
  A warm-up generation of ``n`` points first (worker start-up, the normalisation runs of each worker);
* ``limit``: the same points × scenarios simulated once as a batch (their controls recorded: the built-in
  gait, up to each simulation's end), then MuJoCo's raw rollout of those models with those controls on 1
  and 2 threads (``mujoco.rollout.Rollout``; no Python between control periods): physics steps per second;
* ``vector``: physics steps per second of a zero-action episode of ``Szabadka3-Uphill30-v0`` through a
  vector env of ``n`` sub-envs, each its own random morphology: ``sync`` (Gymnasium's ``SyncVectorEnv``),
  ``async`` (``AsyncVectorEnv``: one process per sub-env) or ``native`` (``SzabadkaVectorEnv`` on
  ``threads`` threads); for ``native`` also MuJoCo's raw threaded rollout (2 threads) of the same models
  with the episode's controls, right after it.  ``repeats`` episodes: the median rate, and for ``native``
  the median of the per-episode ratios to the raw rollout; the peak memory is the process's after the first
  episode (before any raw rollout's buffers).
"""

from __future__ import annotations

import json
import sys
import time

import numpy as np

ENV_ID = "Szabadka3-Uphill30-v0"


def _vmhwm_mb(pid: int | str = "self") -> float:
    with open(f"/proc/{pid}/status") as f:
        for line in f:
            if line.startswith("VmHWM"):
                return float(line.split()[1]) / 1024
    return 0.0


def _peak_memory_mb() -> tuple[float, float]:
    """(this process, this process + its live descendants) peak resident memory [MB]."""
    import psutil

    own = _vmhwm_mb()
    total = own
    for child in psutil.Process().children(recursive=True):
        try:
            total += _vmhwm_mb(child.pid)
        except (FileNotFoundError, ProcessLookupError):
            pass
    return own, total


def _problem(quick: bool):
    from hexapod_gym.app.problem import HexapodProblem
    from hexapod_gym.fitness import EvaluationSettings

    return HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1)) if quick else HexapodProblem()


def _points(problem, n: int, seed: int = 0) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = problem.space.lower, problem.space.upper
    return [lo + rng.random(len(lo)) * (hi - lo) for _ in range(n)]


def _env_path(problem, x) -> float:
    """The multi-scenario fitness of ``x`` through the environments' zero-action episodes (the optimisers'
    path before batching: ``hexapod_gym.rollout`` per scenario), ``info["fitness"]`` weighted."""
    from hexapod_gym.rollout import rollout
    from hexapod_gym.scenarios import GENERIC_ID

    total = 0.0
    for ws in problem.scenarios:
        sc = ws.scenario
        _, info = rollout(GENERIC_ID, problem.morphology(x), slope_deg=sc.slope_deg, payload_kg=sc.payload_kg,
                          friction=sc.friction, gait=sc.gait, settings=problem.settings)
        total += ws.weight * info["fitness"]
    return total


def generation(executor: str, n: int, points: int, quick: bool) -> dict:
    from optimizers.executors import make_backend

    problem = _problem(quick)
    xs = _points(problem, points)
    warm = _points(problem, n, seed=1)
    if executor == "serial-env":
        for x in warm:
            _env_path(problem, x)
        start = time.perf_counter()
        fitness = [_env_path(problem, x) for x in xs]
        elapsed = time.perf_counter() - start
        own, total = _peak_memory_mb()
        return {"evaluations_per_s": points / elapsed, "rss_mb": own, "rss_total_mb": total,
                "fitness": [f.hex() for f in fitness]}
    with make_backend(executor, n, problem) as backend:
        run = backend.run if executor == "serial" else backend.run_batches
        list(run(list(enumerate(warm))))
        start = time.perf_counter()
        outcomes = list(run(list(enumerate(xs))))
        elapsed = time.perf_counter() - start
        own, total = _peak_memory_mb()
    assert len(outcomes) == points and not any(o.error for o in outcomes)
    fitness = [o.evaluation.fitness for o in sorted(outcomes, key=lambda o: o.index)]
    return {"evaluations_per_s": points / elapsed, "rss_mb": own, "rss_total_mb": total,
            "fitness": [f.hex() for f in fitness]}


def _raw_rate(models, controls, initial, nthread: int) -> float:
    import mujoco
    from mujoco import rollout as mj_rollout

    nbatch, nstep = controls.shape[:2]
    datas = [mujoco.MjData(models[0]) for _ in range(max(nthread, 1))]
    sensordata = np.zeros((nbatch, nstep, models[0].nsensordata))
    state = np.zeros((nbatch, nstep, initial.shape[1]))
    with mj_rollout.Rollout(nthread=nthread) as pool:
        start = time.perf_counter()
        pool.rollout(models, datas, initial, controls, nstep=nstep, skip_checks=True, sensordata=sensordata,
                     state=state)
        elapsed = time.perf_counter() - start
    return nbatch * nstep / elapsed


def _recorded(sims) -> tuple[list, np.ndarray, np.ndarray]:
    """Models, per-physics-step controls (each simulation's, padded with its last) and initial states."""
    import mujoco

    full = int(mujoco.mjtState.mjSTATE_FULLPHYSICS)
    longest = max(s.periods_run for s in sims)
    controls = np.zeros((len(sims), longest * sims[0].substeps, sims[0].model.nu))
    initial = np.zeros((len(sims), mujoco.mj_stateSize(sims[0].model, full)))
    for i, s in enumerate(sims):
        ramp = s.ramp_plan[:s.periods_run].reshape(-1, s.model.nu)
        controls[i, :len(ramp)] = ramp
        controls[i, len(ramp):] = ramp[-1]
        s.reset()
        mujoco.mj_getState(s.model, s.data, initial[i], full)
    return [s.model for s in sims], controls, initial


def limit(points: int, quick: bool) -> dict:
    from hexapod_gym.batch import BatchSimulation
    from hexapod_gym.simulation import Simulation

    problem = _problem(quick)
    kwargs = problem.settings.simulation_kwargs()
    sims = [Simulation(problem.morphology(x), ws.scenario, **kwargs) for x in _points(problem, points)
            for ws in problem.scenarios]
    BatchSimulation(sims, threads=1).run()
    steps = sum(s.periods_run for s in sims) * sims[0].substeps
    models, controls, initial = _recorded(sims)
    return {"raw_steps_per_s_1": _raw_rate(models, controls, initial, 0),
            "raw_steps_per_s_2": _raw_rate(models, controls, initial, 2), "steps": steps}


def vector(impl: str, n: int, threads: int, steps: int | None, repeats: int = 1) -> dict:
    import gymnasium as gym

    import hexapod_gym  # noqa: F401  (registers the ids)
    from hexapod_gym.constants import DEFAULT_CONSTANTS
    from hexapod_gym.morphology import Morphology

    lo, hi = _box()
    rng = np.random.default_rng(0)
    bodies = [Morphology.from_vector(lo + rng.random(len(lo)) * (hi - lo)) for _ in range(n)]
    if impl == "native":
        env = gym.make_vec(ENV_ID, num_envs=n, vectorization_mode="vector_entry_point", threads=threads,
                           trace_in_info=True)
        options = {"morphology": bodies}
    else:
        fns = [lambda m=m: gym.make(ENV_ID, morphology=m) for m in bodies]
        env = gym.vector.SyncVectorEnv(fns) if impl == "sync" else gym.vector.AsyncVectorEnv(fns)
        options = None
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    rates, raws = [], []
    for _ in range(repeats):  # the same episode again (a short one: its rate alone is noisy)
        env.reset(seed=0, options=options)
        substeps = env.envs[0].simulation.substeps if impl == "native" else DEFAULT_CONSTANTS.simulation.substeps
        count = 0
        start = time.perf_counter()
        while True:
            _, _, term, trunc, _ = env.step(zero)
            count += 1
            if (steps is not None and count >= steps) or (term | trunc).all():
                break
        rates.append(n * count * substeps / (time.perf_counter() - start))
        if len(rates) == 1:  # the env's own peak memory: before any raw rollout's buffers
            own, total = _peak_memory_mb()
        if impl == "native":  # MuJoCo's raw threaded rollout of the same models and controls, right after
            sims = [e.simulation for e in env.envs]
            models, controls, initial = _recorded(sims)
            raws.append(_raw_rate(models, controls, initial, 2))
    out = {"steps_per_s": float(np.median(rates)), "rss_mb": own, "rss_total_mb": total, "repeats": repeats}
    if impl == "native":
        out["raw_steps_per_s_2"] = float(np.median(raws))
        out["ratio_to_raw_2"] = float(np.median(np.array(rates) / np.array(raws)))
    env.close()
    return out


def _box():
    from hexapod_gym.morphology import PARAMETER_NAMES, Morphology

    return (np.array([Morphology.spec(n).lower for n in PARAMETER_NAMES]),
            np.array([Morphology.spec(n).upper for n in PARAMETER_NAMES]))


if __name__ == "__main__":
    spec = json.loads(sys.argv[1])
    probe = spec.pop("probe")
    print(json.dumps({"generation": generation, "limit": limit, "vector": vector}[probe](**spec)))
