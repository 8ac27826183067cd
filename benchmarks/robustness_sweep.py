"""Robustness sweep: random morphologies from a box wider than the search limits, full protocol.

Each morphology is drawn uniformly from the paper's search box widened by ``--widen`` × its width on
each side and cut to physical validity (``hexapod_gym.morphology.widened_box``), and evaluated on one of
the paper's three scenarios (chosen at random).  Counts how many walked, fell, failed IK, made no
progress or diverged, and checks that none raised, every fitness is finite and every penalty is flagged.

Run ``python benchmarks/robustness_sweep.py [--n 500]``; ``--quick`` for 20.
"""

from __future__ import annotations

import argparse
import collections
import math
import sys
import time

import numpy as np

from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import Morphology, widened_box
from hexapod_gym.scenarios import PAPER_SET


def sample(rng, widen: float) -> Morphology:
    lo, hi = widened_box(widen)
    return Morphology.from_vector(rng.uniform(lo, hi))


def classify(trace, min_progress: float = EvaluationSettings().min_progress) -> str:
    """The outcome read from the raw trace (termination, IK flags, positions), not from the objectives."""
    if trace.termination == "diverged":
        return "diverged"
    if trace.termination.startswith("fall"):
        return "fell"
    if trace.ik_failed[trace.measure_start:trace.measure_stop].any():
        return "ik_failure"
    x = trace.position_slope[:, 0]
    commanded = trace.commanded_speed * (trace.planned_stop - trace.measure_start) * trace.dt
    if x[trace.measure_stop - 1] - x[trace.measure_start - 1] < min_progress * commanded:
        return "no_progress"
    return "walked"


#: The flag each outcome must carry in the evaluation result.
EXPECTED_FLAG = {"diverged": "diverged", "fell": "fall", "ik_failure": "ik_failure", "no_progress": "no_progress"}


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--n", type=int, default=500)
    ap.add_argument("--widen", type=float, default=0.5)
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    n = 20 if args.quick else args.n
    rng = np.random.default_rng(args.seed)
    counts = collections.Counter()
    problems = []
    penalty = EvaluationSettings().fall_penalty
    t0 = time.perf_counter()
    for i in range(n):
        m = sample(rng, args.widen)
        ws = PAPER_SET[int(rng.integers(len(PAPER_SET)))]
        try:
            res = evaluate(m, [ws], return_traces=True)
        except Exception as exc:  # the sweep exists to find these
            counts["raised"] += 1
            problems.append((i, repr(exc)))
            continue
        kind = classify(res.traces[ws.name])
        counts[kind] += 1
        if not math.isfinite(res.multi_fitness):
            problems.append((i, "non-finite fitness"))
        if kind != "walked" and EXPECTED_FLAG[kind] not in res.flags[ws.name]:
            problems.append((i, f"{kind} without its flag (flags: {res.flags[ws.name]})"))
        scored = res.fitness[ws.name]  # the scenario's own fitness (multi_fitness carries its weight)
        if kind in ("diverged", "fell", "no_progress") and not penalty <= scored <= 2 * penalty:
            problems.append((i, f"{kind} scored {scored}, outside the penalty range "
                                f"[{penalty:g}, {2 * penalty:g}]"))
    el = time.perf_counter() - t0
    print(f"{n} morphologies in {el:.0f} s: " + ", ".join(f"{k} {v}" for k, v in sorted(counts.items())))
    for p in problems:
        print("PROBLEM", *p)
    return {"counts": dict(counts), "problems": problems, "seconds": el}


if __name__ == "__main__":
    out = main()
    sys.exit(1 if out["problems"] else 0)
