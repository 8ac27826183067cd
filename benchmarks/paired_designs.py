"""Two checkouts of the package evaluate the same designs: how far a change of the code moves the fitness.

``python benchmarks/paired_designs.py --checkouts OLD_CHECKOUT NEW_CHECKOUT --out DIR`` evaluates the designs of
the fidelity study (the paper's six Table 7 structures, 16 drawn uniformly from the search box, 8 near the main job's
optimum; ``fidelity_levels.designs``) on the paper's Eq. 13 set with each checkout in turn (each first on the path
of a fresh interpreter, the same MuJoCo), and writes ``fitness.csv`` (one row per design: both fitnesses, their
difference, whether the bits agree) and ``report.md`` (the differences' median and maximum, absolute and relative,
Spearman's ρ between the two rankings, how many designs kept their bits).  ``--quick``: three designs at one
measured cycle.  The paired speed of two checkouts is ``mujoco_version_probe.py --checkouts``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

HERE = Path(__file__).resolve().parent


def work(points: list[list[float]], cycles: int | None) -> list[str]:
    """This interpreter's package: each design's Eq. 13 fitness, as hex floats."""
    from hexapod_gym.evaluate import evaluate
    from hexapod_gym.fitness import EvaluationSettings
    from hexapod_gym.morphology import Morphology

    settings = EvaluationSettings() if cycles is None else EvaluationSettings(measured_cycles=cycles)
    return [evaluate(Morphology.from_vector(p), settings=settings).multi_fitness.hex() for p in points]


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--checkouts", nargs=2, type=Path, metavar=("DIR_A", "DIR_B"))
    ap.add_argument("--out", type=Path, default=HERE / "results" / "paired_designs")
    ap.add_argument("--quick", action="store_true", help="three designs, one measured cycle")
    ap.add_argument("--worker", type=Path, help=argparse.SUPPRESS)  # a JSON file of points: evaluate, print
    args = ap.parse_args(argv)
    if args.worker:
        job = json.loads(args.worker.read_text())
        print(json.dumps(work(job["points"], job["cycles"])))
        return 0
    if not args.checkouts:
        ap.error("--checkouts OLD NEW: the two checkouts to compare")
    for d in args.checkouts:
        if not (d / "hexapod_gym" / "__init__.py").is_file():
            ap.error(f"--checkouts: {d} is not a checkout of the package (no hexapod_gym/__init__.py)")

    import pandas as pd

    sys.path.insert(0, str(HERE))
    from fidelity_levels import designs

    from provenance import checkout_run, header

    chosen = designs(16, 8, 0.03, 0)
    cycles = None
    if args.quick:
        chosen, cycles = chosen[:3], 1
    args.out.mkdir(parents=True, exist_ok=True)
    job = args.out / "points.json"
    job.write_text(json.dumps({"points": [v.tolist() for _, _, v in chosen], "cycles": cycles}))
    sides = []
    for checkout in args.checkouts:
        stdout, commit = checkout_run(checkout.resolve(), [str(Path(__file__).resolve()), "--worker", str(job)])
        sides.append((commit, [float.fromhex(h) for h in json.loads(stdout.strip().splitlines()[-1])]))
    job.unlink()
    (ca, fa), (cb, fb) = sides
    df = pd.DataFrame({"design": [n for n, _, _ in chosen], "group": [g for _, g, _ in chosen],
                       "fitness_a": fa, "fitness_b": fb})
    df["difference"] = df.fitness_b - df.fitness_a
    df["same_bits"] = [a.hex() == b.hex() for a, b in zip(fa, fb)]
    df.to_csv(args.out / "fitness.csv", index=False)
    rel = (df.difference.abs() / df.fitness_a.abs())
    rho = df.fitness_a.corr(df.fitness_b, method="spearman")
    groups = ", ".join(f"{n} {g}" for g, n in df.group.value_counts(sort=False).items())
    lines = ["# One set of designs on two checkouts", "", header(), "",
             f"A: checkout {ca}, B: checkout {cb}; {len(df)} designs ({groups}), "
             f"the Eq. 13 fitness{' at one measured cycle' if cycles else ''}.", "",
             "| designs with the same bits | median abs. difference | max abs. difference | max relative "
             "| ρ of the rankings |",
             "|---|---|---|---|---|",
             f"| {int(df.same_bits.sum())} of {len(df)} | {df.difference.abs().median():.3g} | "
             f"{df.difference.abs().max():.3g} | {rel.max():.3g} | {rho:.6f} |", "",
             "Per design: `fitness.csv`.", ""]
    (args.out / "report.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return 0


if __name__ == "__main__":
    sys.exit(main())
