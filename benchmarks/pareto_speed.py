"""The multi-objective problem's speed against the scalar problem's, on the same generation.

``hexapod-gym pareto`` evaluates ``HexapodMOProblem``, ``hexapod-gym optimize`` ``HexapodProblem``; both step a
generation as one ``evaluate_batch`` on ``--threads`` threads.  This measures one generation of ``--points``
seeded random designs of the search box on the paper's three scenarios with each problem, in the paired order
scalar, vector, vector, scalar per repeat (so a drift of the host's speed falls on both alike), and reports the
median wall time of each and the median of the paired ratios (vector / scalar), with the host's raw step rate.

    python benchmarks/pareto_speed.py --out benchmarks/reference/pareto_speed
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

import numpy as np

from hexapod_gym.app.mo_problem import HexapodMOProblem
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.scenarios import PAPER_SET

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import header  # noqa: E402

RESULTS = Path(__file__).resolve().parent / "results" / "pareto_speed"


def generation(points: int, seed: int, problem) -> list[np.ndarray]:
    rng = np.random.default_rng(seed)
    lo, hi = problem.space.lower, problem.space.upper
    return [lo + rng.random(len(lo)) * (hi - lo) for _ in range(points)]


def main(argv: list[str] | None = None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--points", type=int, default=20, help="designs in the generation (default 20)")
    ap.add_argument("--repeats", type=int, default=3, help="paired repeats (default 3)")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--cycles", type=int, default=None, help="measured cycles (default: the protocol's)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--quick", action="store_true", help="2 points, 1 repeat, 1 measured cycle, flat only")
    args = ap.parse_args(argv)
    if args.quick:
        args.points, args.repeats, args.cycles = 2, 1, 1
    scenarios = ["flat"] if args.quick else PAPER_SET
    settings = EvaluationSettings(measured_cycles=args.cycles)
    scalar, vector = HexapodProblem(scenarios, settings), HexapodMOProblem(scenarios, settings)
    xs = generation(args.points, args.seed, scalar)
    scalar.evaluate_batch(xs[:1], threads=1)  # normalisation runs and first builds, out of the timings
    vector.evaluate_batch(xs[:1], threads=1)

    def timed(problem) -> tuple[float, list]:
        t = time.perf_counter()
        out = problem.evaluate_batch(xs, threads=args.threads)
        return time.perf_counter() - t, out

    times = {"scalar": [], "vector": []}
    for _ in range(args.repeats):
        for name, problem in (("scalar", scalar), ("vector", vector), ("vector", vector), ("scalar", scalar)):
            dt, out = timed(problem)
            times[name].append(dt)
            if name == "scalar":
                fitness = [e.fitness for e in out]
            else:
                vector_fitness = [e.fitness for e in out]
    ratios = [(v1 + v2) / (s1 + s2) for s1, v1, v2, s2 in zip(times["scalar"][0::2], times["vector"][0::2],
                                                             times["vector"][1::2], times["scalar"][1::2])]
    summary = {
        "points": args.points, "repeats": args.repeats, "threads": args.threads,
        "scenarios": [getattr(s, "name", s) for s in scalar.scenarios],
        "scalar_median_s": statistics.median(times["scalar"]), "vector_median_s": statistics.median(times["vector"]),
        "vector_over_scalar_median": statistics.median(ratios), "ratios": ratios,
        "same_fitness": fitness == vector_fitness, "times_s": times,
    }
    args.out.mkdir(parents=True, exist_ok=True)
    (args.out / "pareto_speed.json").write_text(json.dumps(summary, indent=1) + "\n")
    made = header(None if argv is None else [sys.argv[0], *argv])
    lines = ["# The multi-objective problem's speed against the scalar problem's", "", made,
             f"One generation of {args.points} seeded random designs on {', '.join(summary['scenarios'])}, "
             f"`evaluate_batch` on {args.threads} threads; {args.repeats} paired repeats (scalar, vector, vector, "
             "scalar).", "",
             "| problem | median wall time [s] | evaluations/s |", "|---|---|---|",
             f"| `HexapodProblem` (optimize) | {summary['scalar_median_s']:.2f} | "
             f"{args.points / summary['scalar_median_s']:.2f} |",
             f"| `HexapodMOProblem` (pareto) | {summary['vector_median_s']:.2f} | "
             f"{args.points / summary['vector_median_s']:.2f} |", "",
             f"Median paired ratio vector / scalar: **{summary['vector_over_scalar_median']:.3f}** "
             f"(each repeat: {', '.join(f'{r:.3f}' for r in ratios)}); the Eq. 13 fitness the vector problem "
             f"records is the scalar problem's, bit for bit: {summary['same_fitness']}.", ""]
    (args.out / "report.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return summary


if __name__ == "__main__":
    main()
