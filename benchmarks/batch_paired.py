"""Paired speed ratios of the batch paths, for comparing two versions of the code under a shared load.

``python benchmarks/batch_paired.py POINTS REPEATS [KINDS]`` (run it from outside the repository, with the version to
measure first on ``PYTHONPATH``, e.g. a ``git archive`` of an older commit; the worktree's own code otherwise)
times, in one process and back to back on the same ``POINTS`` random points of the 3-scenario problem
(``batch_probes._points``, seed 0), each repeat: ``serial``, ``batched x1``, ``batched x2`` and ``processes x2``
(``optimizers.executors`` backends, each warmed up once), MuJoCo's raw rollout of the same models with the
recorded controls on 1 and 2 threads (``batch_probes._raw_rate``, as evaluations per second), and the native
vector env N = 8 on 2 threads with the raw rollout of its own models (``batch_probes.vector``).  It checks that
every backend gives the same fitnesses bit for bit, prints each repeat on stderr and one JSON line at the end.
A ratio of two of its rates is measured at one load, seconds apart: on a shared machine, the way to compare
versions is medians of such ratios over repeats and over processes run alternately (before, after, after,
before), not the rates of ``simulation_speed.py --batch``, whose probes run minutes apart.  ``KINDS``
(e.g. ``batched:2,processes:2``): only these backends, with the 2-thread raw rollout and no vector env.
"""
import json
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))
import batch_probes as bp

import hexapod_gym
from hexapod_gym.batch import BatchSimulation
from hexapod_gym.simulation import Simulation
from optimizers.executors import make_backend


def setup(points: int, kinds) -> tuple:
    """The paired tools' common start: ``points`` random points of the 3-scenario problem, the ``kinds``
    backends (executor, workers) warmed up once, and the same points' physics steps and recorded rollout inputs
    (``batch_probes._recorded``) for the raw-rollout rates."""
    problem = bp._problem(False)
    xs = bp._points(problem, points)
    kwargs = problem.settings.simulation_kwargs()
    backends = {(e, n): make_backend(e, n, problem) for e, n in kinds}
    for (e, n), b in backends.items():  # warm-up (worker start-up, normalisation runs)
        b.__enter__()
        run = b.run if e == "serial" else b.run_batches
        list(run(list(enumerate(bp._points(problem, n, seed=1)))))
    sims = [Simulation(problem.morphology(x), ws.scenario, **kwargs) for x in xs for ws in problem.scenarios]
    BatchSimulation(sims, threads=1).run()
    steps = sum(s.periods_run for s in sims) * sims[0].substeps
    return xs, backends, steps, bp._recorded(sims)


def main():
    points, repeats = int(sys.argv[1]), int(sys.argv[2])
    kinds = (("serial", 1), ("batched", 1), ("batched", 2), ("processes", 2))
    with_vector = True
    if len(sys.argv) > 3:  # e.g. "batched:2,processes:2": only these backends, and no vector env
        kinds = tuple((e, int(n)) for e, n in (k.split(":") for k in sys.argv[3].split(",")))
        with_vector = False
    xs, backends, steps, (models, controls, initial) = setup(points, kinds)
    out = {"version": hexapod_gym.__file__, "points": points, "steps": steps, "reps": []}
    fitness = None
    for _ in range(repeats):
        rec = {}
        for (e, n), b in backends.items():
            run = b.run if e == "serial" else b.run_batches
            t = time.perf_counter()
            got = list(run(list(enumerate(xs))))
            rec[f"{e}x{n}"] = points / (time.perf_counter() - t)
            f = [o.evaluation.fitness.hex() for o in sorted(got, key=lambda o: o.index)]
            assert fitness is None or f == fitness, (e, n)
            fitness = f
        if with_vector:
            rec["raw1"] = bp._raw_rate(models, controls, initial, 0) * points / steps
        rec["raw2"] = bp._raw_rate(models, controls, initial, 2) * points / steps
        if with_vector:
            v = bp.vector("native", 8, 2, None)
            rec["vec8"], rec["vec8_raw2"] = v["steps_per_s"], v["raw_steps_per_s_2"]
        out["reps"].append(rec)
        print(time.strftime("%H:%M:%S"), rec, file=sys.stderr, flush=True)
    for b in backends.values():
        b.__exit__(None, None, None)
    out["fitness"] = fitness
    print(json.dumps(out))


if __name__ == "__main__":
    main()
