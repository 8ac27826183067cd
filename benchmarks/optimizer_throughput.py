"""Throughput, memory and store size of the optimiser infrastructure (``optimizers.minimize``).

Measures

1. evaluations per second with 1 and 2 local worker processes and a 2-worker Dask ``LocalCluster`` (plus
   serial, in-process, for reference): PSO (popsize 16) over ``--evals`` evaluations of the problem.
   ``steady`` counts from the completion of the first ``2 × workers`` evaluations to the last (pool start-up
   excluded), ``total`` is the whole ``minimize`` call.  Target: 2 processes ≥ 1.8 × 1.
2. peak RSS of this (the optimiser's) process, ``ru_maxrss``, sampled every 100 evaluations of a serial PSO
   run (popsize 50) of ``--memory-evals`` evaluations with a run store.  Target: < 10 % growth after the
   first 200.  Always on the burn stand-in with zero work (19 parameters, 30 objectives: the shape of the
   hexapod problem's rows), since the optimiser's memory does not depend on the cost of an evaluation.
3. the run store's size per 1000 evaluations (that run's SQLite file after it is closed).

Problems (``--problem``):

- ``burn`` (default): a 19-parameter quadratic that burns a fixed amount of pure-Python CPU work per
  evaluation (calibrated on this machine to ``--eval-seconds``, default 0.1 s, when run alone) and returns
  30 objectives named like the hexapod's (``"flat.f_E"`` …), so that store rows have a realistic size.
  Fixed work, not a fixed time: contention from other processes slows it down honestly.
- ``hexapod``: ``hexapod_gym.app.problem.HexapodProblem()``, the real one (about 0.8 s per evaluation).

Writes ``benchmarks/results/optimizer_throughput.csv`` (or ``--output``) and prints a table.
``--quick`` is a smoke test (tiny run sizes; the numbers mean little).

    python benchmarks/optimizer_throughput.py [--problem burn|hexapod] [--quick]
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile
import time
from pathlib import Path

import numpy as np

import optimizers
from optimizers import ElementwiseProblem, Evaluation, Problem, QuadraticProblem

RESULTS = Path(__file__).resolve().parent / "results" / "optimizer_throughput.csv"
SCENARIOS = ("flat", "uphill", "downhill")
TERMS = ("f_E", "f_d", "f_r", "f_tau", "fitness", "distance_m", "energy_J", "speed_mps", "roll_deg", "torque_Nm")


def _burn(iterations: int) -> float:
    acc = 0.0
    for i in range(iterations):
        acc += (i & 7) * 1e-12
    return acc


def calibrate(seconds: float) -> int:
    """Loop iterations of :func:`_burn` that take ``seconds`` on one core of this machine (best of 3)."""
    n = 200_000
    best = min(_timed(n) for _ in range(3))
    return max(0, int(round(n * seconds / best)))


def _timed(n: int) -> float:
    start = time.perf_counter()
    _burn(n)
    return time.perf_counter() - start


class BurnProblem(ElementwiseProblem):
    """A quadratic that burns ``work`` loop iterations of pure CPU per evaluation; 30 objectives."""

    def __init__(self, work: int, dim: int = 19):
        self.work = work
        self.quadratic = QuadraticProblem(dim, x0=np.ones(dim))
        self.space = self.quadratic.space

    def evaluate(self, x):
        _burn(self.work)
        f = self.quadratic.evaluate(x).fitness
        objectives = {f"{s}.{t}": f * (i + 1) + 0.1 * j for i, s in enumerate(SCENARIOS) for j, t in enumerate(TERMS)}
        return Evaluation(f, objectives)

    def describe(self):
        return {**self.quadratic.describe(), "class": "BurnProblem", "work": self.work}


def make_problem(name: str, eval_seconds: float) -> Problem:
    """The problem to time."""
    if name == "hexapod":
        from hexapod_gym.app.problem import HexapodProblem

        return HexapodProblem()
    return BurnProblem(calibrate(eval_seconds))


#: PSO's population in the throughput runs.
POPSIZE = 16


def throughput(problem: Problem, evals: int, executor: str, n_workers: int, popsize: int = POPSIZE
               ) -> dict[str, float]:
    """Evaluations per second over the run (``total``) and after its first generation (``steady``).  ``evals``
    must span two generations at least: within the first, "steady" would time the pool's start-up."""
    if evals < 2 * popsize:
        raise ValueError(f"throughput: {evals} evaluations are less than two generations of popsize {popsize}; "
                         f"the steady state is measured after the first generation, give at least {2 * popsize}")
    start = time.perf_counter()
    result = optimizers.minimize(problem, evals, optimizer="pso", options={"popsize": popsize}, executor=executor,
                                 n_workers=n_workers, seed=0, progress=False)
    total_s = time.perf_counter() - start
    done = np.sort(result.history["wall_time_s"].to_numpy())
    # steady state: the generations after the first (which pays the workers' start and warm-up); counted by
    # generation, not by completion, since a batching problem completes a worker's share all at once
    first = popsize - 1
    steady = (len(done) - 1 - first) / (done[-1] - done[first])
    return {"steady": steady, "total": evals / total_s, "mean_eval_s": float(result.history["eval_time_s"].mean())}


def memory_and_store(problem: Problem, evals: int, directory: Path) -> tuple[list[tuple[int, float]], float]:
    samples: list[tuple[int, float]] = []
    next_sample = [100]

    def sample(info):
        while info.n_evaluations >= next_sample[0]:
            samples.append((next_sample[0], resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024.0))
            next_sample[0] += 100

    path = directory / "memory.db"
    optimizers.minimize(problem, evals, optimizer="pso", options={"popsize": 50}, callback=sample, store=path,
                        progress=False)
    return samples, path.stat().st_size / evals * 1000.0


def main(argv=None) -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--problem", choices=("burn", "hexapod"), default="burn")
    parser.add_argument("--eval-seconds", type=float, default=0.1, help="CPU time per burn evaluation, s")
    parser.add_argument("--evals", type=int, default=120, help="evaluations per throughput configuration")
    parser.add_argument("--memory-evals", type=int, default=5000, help="evaluations of the memory/store run")
    parser.add_argument("--quick", action="store_true", help="smoke test: tiny runs")
    parser.add_argument("--output", type=Path, default=RESULTS, help="CSV file to write")
    args = parser.parse_args(argv)
    if args.quick:
        args.eval_seconds, args.evals, args.memory_evals = 0.005, 2 * POPSIZE, 300
    if args.evals < 2 * POPSIZE:
        parser.error(f"--evals must be at least {2 * POPSIZE} (two generations of popsize {POPSIZE}: the steady "
                     f"state is measured after the first), got {args.evals}")

    import pandas as pd

    problem = make_problem(args.problem, args.eval_seconds)
    rows = []
    for executor, n in (("serial", 1), ("processes", 1), ("processes", 2), ("dask-local", 2)):
        r = throughput(problem, args.evals, executor, n)
        config = f"{executor}×{n}"
        rows += [("throughput", config, "evals_per_s_steady", r["steady"], "1/s"),
                 ("throughput", config, "evals_per_s_total", r["total"], "1/s"),
                 ("throughput", config, "mean_eval_time", r["mean_eval_s"], "s")]
    rate = {c: v for b, c, m, v, u in rows if m == "evals_per_s_steady"}
    rows += [("throughput", "processes×2 / processes×1", "speed-up", rate["processes×2"] / rate["processes×1"], "×"),
             ("throughput", "dask-local×2 / processes×1", "speed-up", rate["dask-local×2"] / rate["processes×1"], "×")]

    with tempfile.TemporaryDirectory() as tmp:
        samples, store_bytes = memory_and_store(BurnProblem(0), args.memory_evals, Path(tmp))
    rows += [("memory", "serial", f"peak_rss_at_{n}", mb, "MB") for n, mb in samples]
    at_200 = dict(samples).get(200)
    if at_200 is not None:
        rows.append(("memory", "serial", "growth_after_200", (samples[-1][1] - at_200) / at_200 * 100.0, "%"))
    rows.append(("store", "serial", "size_per_1000_evals", store_bytes / 1e6, "MB"))

    table = pd.DataFrame(rows, columns=["benchmark", "config", "metric", "value", "unit"])
    table.insert(0, "problem", args.problem)
    args.output.parent.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.output, index=False)
    shown = table[~table["metric"].str.startswith("peak_rss_at_") | table["metric"].isin(
        [f"peak_rss_at_{n}" for n in (100, 200, samples[-1][0])])]
    print(f"problem={args.problem}  evals/config={args.evals}  memory run={args.memory_evals} evals  "
          f"cpu cores={os.cpu_count()}  load avg={os.getloadavg()[0]:.2f}")
    print(shown.to_string(index=False, float_format=lambda v: f"{v:.4g}"))
    print(f"wrote {args.output}")


if __name__ == "__main__":
    main()
