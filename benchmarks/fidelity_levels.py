"""How far does a cheaper simulation rank the designs as a fine one does?  The table the fidelity levels are chosen by.

Each candidate level (:class:`hexapod_gym.fidelity.Fidelity`: integrator, physics step, measured cycles, scenario set)
evaluates the same designs on the hexapod problem (``HexapodProblem(fidelity=…)``, Eq. 13, each level normalised by
the initial structure at that level), and so does the reference, ``implicitfast`` at 0.125 ms with the paper's three
measured cycles and Eq. 13's set.  Per candidate: the median and 90th percentile of ``|F(level) − F(reference)|``,
Spearman's ρ between the two rankings over all designs and over the good designs alone (where an optimiser decides),
the median CPU time of one evaluation (process time of this one process) and its median physics steps (the
host-independent cost).

Designs: the paper's six Table 7 structures, ``--random`` designs drawn uniformly (seeded) from the search box, and
``--good`` designs near the main job's optimum (the optimum itself and perturbations of it by a normal step of
``--spread`` of each parameter's range, clipped into the box).

Outputs (``--out``): ``designs.csv`` (one row per design and level), ``summary.csv`` and ``report.md``.
``python benchmarks/fidelity_levels.py``, or ``--quick`` (three designs, flat ground, one measured cycle, three
levels: a test that the table is made, not a measurement).
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fidelity import FIDELITIES, FLAT_AS_SET, Fidelity
from hexapod_gym.morphology import PARAMETERS, TABLE7_COLUMNS, Morphology, paper_optimum
from hexapod_gym.scenarios import PAPER_SET

from provenance import header

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "fidelity"
MAIN_JOB = ROOT / "benchmarks" / "reference" / "main-job" / "summary.json"

REFERENCE = Fidelity("reference", "implicitfast", 0.000125, 3, PAPER_SET)
CANDIDATES = (
    Fidelity("implicitfast 0.5 ms", "implicitfast", 0.0005, 3),
    Fidelity("implicitfast 1 ms", "implicitfast", 0.001, 3),
    Fidelity("discrete 0.5 ms", "discrete", 0.0005, 3),
    Fidelity("discrete 1 ms", "discrete", 0.001, 3),
    Fidelity("discrete 2 ms", "discrete", 0.002, 3),
    Fidelity("implicitfast 0.5 ms, 1 cycle", "implicitfast", 0.0005, 1),
    Fidelity("implicitfast 0.5 ms, flat only", "implicitfast", 0.0005, 3, FLAT_AS_SET),
    Fidelity("discrete 1 ms, 1 cycle", "discrete", 0.001, 1),
    Fidelity("discrete 2 ms, 1 cycle", "discrete", 0.002, 1),
    Fidelity("discrete 2 ms, 1 cycle, flat only", "discrete", 0.002, 1, FLAT_AS_SET),
)


def _quick(level: Fidelity) -> Fidelity:
    return Fidelity(level.name, level.integrator, level.timestep, 1, FLAT_AS_SET)


def named_level(level: Fidelity) -> str:
    """The name of the shipped level (``FIDELITIES``) with ``level``'s definition, or ``""``."""
    key = (level.integrator, level.timestep, level.measured_cycles, level.scenarios)
    return next((f.name for f in FIDELITIES.values()
                 if (f.integrator, f.timestep, f.measured_cycles, f.scenarios) == key), "")


def designs(n_random: int, n_good: int, spread: float, seed: int) -> list[tuple[str, str, np.ndarray]]:
    """(name, group, 19-vector): Table 7, uniform in the box, near the main job's optimum."""
    out = [(c, "table7", paper_optimum(c).to_vector()) for c in TABLE7_COLUMNS]
    lo = np.array([p.lower for p in PARAMETERS])
    hi = np.array([p.upper for p in PARAMETERS])
    rng = np.random.default_rng(seed)
    out += [(f"uniform{i}", "uniform", lo + rng.random(len(lo)) * (hi - lo)) for i in range(n_random)]
    best = json.loads(MAIN_JOB.read_text())["best_parameters"]
    optimum = Morphology(**{k: v["value"] for k, v in best.items()}).to_vector()
    good = [optimum] + [np.clip(optimum + rng.normal(0.0, spread, len(lo)) * (hi - lo), lo, hi)
                        for _ in range(n_good - 1)]
    out += [(f"good{i}", "good", v) for i, v in enumerate(good[:n_good])]
    return out


def measure(level: Fidelity, points) -> list[dict]:
    problem = HexapodProblem(fidelity=level)
    problem.warm_up()  # the normalisation at this level, outside the timed evaluations
    rows = []
    for name, group, x in points:
        t = time.process_time()
        ev = problem.evaluate(x)
        rows.append({"design": name, "group": group, "level": level.name, "fitness": ev.fitness,
                     "cpu_s": time.process_time() - t, "physics_steps": int(ev.objectives["physics_steps"]),
                     "flags": " ".join(ev.flags)})
    return rows


def summarise(df: pd.DataFrame, levels) -> pd.DataFrame:
    ref = df[df.level == REFERENCE.name].set_index("design")
    ref_cpu, ref_steps = ref.cpu_s.median(), ref.physics_steps.median()
    out = []
    for level in levels:
        own = df[df.level == level.name].set_index("design").loc[ref.index]
        err = (own.fitness - ref.fitness).abs()
        good = ref.group == "good"
        out.append({
            "level": level.name, "named": named_level(level), "integrator": level.integrator,
            "timestep_ms": level.timestep * 1e3, "measured_cycles": level.measured_cycles,
            "scenarios": "+".join(f"{ws.weight:g}·{ws.name}" for ws in level.scenarios),
            "median_abs_deviation": err.median(), "p90_abs_deviation": err.quantile(0.9),
            "max_abs_deviation": err.max(),
            "spearman_all": own.fitness.corr(ref.fitness, method="spearman"),
            "spearman_good": own.fitness[good].corr(ref.fitness[good], method="spearman"),
            "median_abs_deviation_good": err[good].median(),
            "cpu_s_median": own.cpu_s.median(), "cpu_ratio_to_reference": own.cpu_s.median() / ref_cpu,
            "physics_steps_median": own.physics_steps.median(),
            "steps_ratio_to_reference": own.physics_steps.median() / ref_steps})
    return pd.DataFrame(out)


def report(summary: pd.DataFrame, df: pd.DataFrame, head: str, spread: float, reference: Fidelity) -> str:
    n = df.design.nunique()
    groups = df[df.level == REFERENCE.name].group.value_counts()
    lines = [f"# Fidelity levels: {n} designs against {reference.integrator} at "
             f"{reference.timestep * 1e3:g} ms, {reference.measured_cycles} measured cycle(s), "
             f"{'+'.join(f'{ws.weight:g}·{ws.name}' for ws in reference.scenarios)}", "",
             head, f"Designs: {groups.get('table7', 0)} of the Table 7 structures, {groups.get('uniform', 0)} "
             f"uniform in the search box, {groups.get('good', 0)} good ones (the main job's optimum and perturbations "
             f"of it by {spread:g} of each range).  Deviation: |F(level) − F(reference)| of Eq. 13; ρ: Spearman's rank "
             "correlation with the reference; CPU: the median process time of one evaluation on this (loaded, "
             "shared) host, its ratio to the reference's carries to another host better than the seconds; physics "
             "steps: the median simulated steps of one evaluation (every scenario; a fall ends early).", "",
             "| level | named | median abs. dev. | p90 | max | ρ all | ρ good | median abs. dev. good | "
             "CPU s / eval | CPU × ref. | physics steps / eval | steps × ref. |",
             "|---|---|---|---|---|---|---|---|---|---|---|---|"]
    for r in summary.itertuples():
        lines.append(f"| {r.level} | {r.named or '—'} | {r.median_abs_deviation:.3f} | {r.p90_abs_deviation:.3f} | "
                     f"{r.max_abs_deviation:.3f} | {r.spearman_all:.3f} | {r.spearman_good:.3f} | "
                     f"{r.median_abs_deviation_good:.3f} | {r.cpu_s_median:.2f} | {r.cpu_ratio_to_reference:.3f} | "
                     f"{r.physics_steps_median:,.0f} | {r.steps_ratio_to_reference:.3f} |")
    wide = df.pivot(index="design", columns="level", values="fitness").loc[df.design.unique()]
    lines += ["", "Fitness per design and level:", "", wide.round(4).to_markdown()]
    return "\n".join(lines) + "\n"


def retable(source: Path, out: Path, spread: float) -> int:
    df = pd.read_csv(source / "designs.csv", keep_default_na=False)
    made = [line for line in (source / "report.md").read_text().splitlines()[:6] if line.startswith("- ")]
    command = " ".join(shlex.quote(a) for a in [os.path.relpath(sys.argv[0]), *sys.argv[1:]])
    head = "\n".join([*made, f"- tables re-made from its designs.csv: `python {command}`"]) + "\n"
    candidates = [c for c in CANDIDATES if c.name in set(df.level)]
    summary = summarise(df, candidates)
    out.mkdir(parents=True, exist_ok=True)
    if out.resolve() != source.resolve():
        df.to_csv(out / "designs.csv", index=False)
    summary.to_csv(out / "summary.csv", index=False)
    (out / "report.md").write_text(report(summary, df, head, spread, REFERENCE))
    return 0


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--random", type=int, default=16, help="designs uniform in the search box")
    ap.add_argument("--good", type=int, default=8, help="designs near the main job's optimum (the optimum included)")
    ap.add_argument("--spread", type=float, default=0.03, help="perturbation of the good designs, a fraction of "
                                                                "each parameter's range (normal σ)")
    ap.add_argument("--seed", type=int, default=1)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--quick", action="store_true", help="3 designs, flat ground, 1 measured cycle, 3 levels")
    ap.add_argument("--tables-from", type=Path, metavar="DIR", help="re-make summary.csv and report.md from DIR's "
                    "designs.csv (no simulation; its report's provenance kept), the levels named by today's table")
    args = ap.parse_args(argv)
    if args.tables_from is not None:
        return retable(args.tables_from, args.out, args.spread)
    if args.random < 0 or args.good < 2 or not 0 < args.spread <= 1:
        ap.error("--random must be ≥ 0, --good ≥ 2 and --spread in (0, 1]")
    points = designs(args.random, args.good, args.spread, args.seed)
    reference, candidates = REFERENCE, CANDIDATES
    if args.quick:
        points = [points[0], points[6], points[-1], points[-2]]
        reference = _quick(Fidelity(REFERENCE.name, "implicitfast", 0.00025, 1))
        candidates = tuple(_quick(c) for c in CANDIDATES[3:5])
    rows = []
    args.out.mkdir(parents=True, exist_ok=True)
    for level in (reference, *candidates):
        rows += measure(level, points)
        pd.DataFrame(rows).to_csv(args.out / "designs.csv", index=False)  # each level kept as it is done
        print(f"{level.name}: done", flush=True)
    df = pd.DataFrame(rows)
    summary = summarise(df, candidates)
    summary.to_csv(args.out / "summary.csv", index=False)
    text = report(summary, df, header(), args.spread, reference)
    (args.out / "report.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
