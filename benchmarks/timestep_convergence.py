"""Does the physics step resolve the model?  The Eq. 13 fitness and the stance feet against the time step.

A fitness that changes when only the integration step changes is a property of the integrator, not of the
robot, and an optimiser will exploit it.  This benchmark evaluates a fixed set of designs — the initial
structure, the paper's six Table 7 structures, the shipped main-job optimum and ``--random`` designs drawn
uniformly (seeded) from the search box — on the paper's Eq. 13 set at each ``--timesteps`` value, with every
other constant unchanged (the normalising reference is the initial structure at the same step, so it scores 12
at every step), and reports the deviation from the finest step: median, 90th percentile and largest
``|F(dt) − F(dt_min)|``, and the median wall time of one 3-scenario evaluation.  It also measures the paper's
final structure on flat ground — the median sliding of its stance feet (``diagnostics.stance_slip``) and the
fraction of its mid-stance samples with no normal force on the foot (a foot that hops) — at each step.

Outputs (``--out``): ``designs.csv`` (one row per design: fitness and time at each step), ``summary.csv`` and
``report.md``.  ``python benchmarks/timestep_convergence.py`` or ``--quick`` (two
designs, flat ground, one measured cycle, two steps).
"""

from __future__ import annotations

import argparse
import json
import time
from concurrent.futures import ProcessPoolExecutor
from dataclasses import replace
from pathlib import Path

import numpy as np
import pandas as pd

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.diagnostics import stance_slip
from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import PARAMETERS, TABLE7_COLUMNS, Morphology, paper_optimum
from hexapod_gym.scenario import Scenario

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "timestep_convergence"
MAIN_JOB = ROOT / "benchmarks" / "reference" / "main-job" / "summary.json"
#: The paper's Table 7 columns (``paper_optimum``).


def constants_at(dt: float):
    return replace(DEFAULT_CONSTANTS, simulation=replace(DEFAULT_CONSTANTS.simulation, timestep=dt))


def _evaluate(job):
    name, vector, timesteps, scenarios, cycles = job
    m = Morphology.from_vector(vector)
    row = {"design": name}
    for dt in timesteps:
        settings = EvaluationSettings(constants=constants_at(dt), measured_cycles=cycles)
        t = time.perf_counter()
        r = evaluate(m, scenarios, settings) if scenarios else evaluate(m, settings=settings)
        row[f"fitness_{dt * 1e3:g}ms"] = r.multi_fitness
        row[f"seconds_{dt * 1e3:g}ms"] = time.perf_counter() - t
    return row


def _final_structure_feet(dt: float, cycles):
    s = stance_slip(paper_optimum(), Scenario(), constants=constants_at(dt), measured_cycles=cycles)
    tr = s.trace
    w = slice(tr.measure_start, tr.measure_stop)
    stance = tr.stance[w].astype(bool)
    return {"timestep_ms": dt * 1e3, "final_flat_slip_mm": s.median_contact * 1e3,
            "final_flat_unloaded_stance_fraction": float((tr.foot_force[w][stance] <= 0).mean())}


def designs(n_random: int, seed: int, quick: bool) -> list[tuple[str, np.ndarray]]:
    out = [("initial", Morphology().to_vector())]
    out += [(c, paper_optimum(c).to_vector()) for c in TABLE7_COLUMNS]
    if MAIN_JOB.exists():
        best = json.loads(MAIN_JOB.read_text())["best_parameters"]
        out.append(("main_job", Morphology(**{k: v["value"] for k, v in best.items()}).to_vector()))
    lo = np.array([p.lower for p in PARAMETERS])
    hi = np.array([p.upper for p in PARAMETERS])
    rng = np.random.default_rng(seed)
    out += [(f"random{i}", lo + rng.random(len(lo)) * (hi - lo)) for i in range(n_random)]
    return out[-2:] if quick else out


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--timesteps", type=float, nargs="+", default=[1.0, 0.5, 0.25, 0.125], help="[ms]")
    ap.add_argument("--random", type=int, default=16, help="random designs from the search box")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--quick", action="store_true", help="two designs, flat ground, 1 measured cycle, 1 and 0.5 ms")
    args = ap.parse_args(argv)
    timesteps = sorted({round(t * 1e-3, 9) for t in ([1.0, 0.5] if args.quick else args.timesteps)}, reverse=True)
    if len(timesteps) < 2:
        ap.error("--timesteps needs at least two values")
    scenarios, cycles = (["flat"], 1) if args.quick else (None, None)
    jobs = [(n, v, timesteps, scenarios, cycles) for n, v in designs(args.random, args.seed, args.quick)]
    with ProcessPoolExecutor(max(1, args.workers)) as ex:
        rows = list(ex.map(_evaluate, jobs))
        feet = list(ex.map(_final_structure_feet, timesteps, [cycles] * len(timesteps)))
    df = pd.DataFrame(rows)
    finest = f"fitness_{timesteps[-1] * 1e3:g}ms"
    summary = []
    for dt, foot in zip(timesteps, feet):
        key = f"{dt * 1e3:g}ms"
        err = (df[f"fitness_{key}"] - df[finest]).abs()
        summary.append({**foot, "median_abs_deviation": err.median(), "p90_abs_deviation": err.quantile(0.9),
                        "max_abs_deviation": err.max(), "median_seconds": df[f"seconds_{key}"].median()})
    summary = pd.DataFrame(summary)
    args.out.mkdir(parents=True, exist_ok=True)
    df.to_csv(args.out / "designs.csv", index=False)
    summary.to_csv(args.out / "summary.csv", index=False)
    lines = [f"# Time-step convergence ({len(df)} designs; deviation from {timesteps[-1] * 1e3:g} ms)", "",
             "| step [ms] | median abs dev. | p90 | max | s per evaluation (median) | final structure, flat: slip [mm] "
             "| unloaded mid-stance samples |", "|---|---|---|---|---|---|---|"]
    for r in summary.itertuples():
        lines.append(f"| {r.timestep_ms:g} | {r.median_abs_deviation:.4f} | {r.p90_abs_deviation:.4f} | "
                     f"{r.max_abs_deviation:.4f} | {r.median_seconds:.3f} | {r.final_flat_slip_mm:.2f} | "
                     f"{r.final_flat_unloaded_stance_fraction:.3f} |")
    lines += ["", "Fitness per design:", "", df.round(4).to_markdown(index=False)]
    (args.out / "report.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines[:4 + len(summary)]))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
