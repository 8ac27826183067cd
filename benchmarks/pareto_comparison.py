"""Multi-objective optimiser comparison on the hexapod's design trade-off, in the field's convention.

Problem: ``HexapodMOProblem()`` — Eq. 12's energy, rotation and torque terms as a vector over the paper's
Eq. 13 scenario set (2·flat + Uphill30 + Downhill30), 3 measured cycles.  Optimisers (default: nsga2,
nsga3, smsemoa, moead, mo-random, and the scalarised pso and two-step on Eq. 13 for comparison) × 5 seeds ×
one fixed budget, population 20.  Cost is counted in evaluations.

Quality indicator (fixed before any run, as the field requires — never derived from the fronts found):

* normalisation: each objective divided by the initial structure's value, ``F̂_o = F_o / F_o(initial)``
  (1 = the paper's initial structure, which Eq. 12 normalises by too);
* hypervolume of the non-dominated set of **all evaluations so far** (an unbounded archive, so every
  optimiser, scalar ones included, is measured the same way) with the reference point ``(1.1, 1.1, 1.1)``
  (``hexapod_gym.app.pareto_run.REFERENCE_POINT``): designs at most 10 % worse than the initial structure in
  every objective count; the initial structure alone scores 0.001.  Computed exactly (``moocore``).

Outputs (in ``--out``): ``runs.csv`` (optimiser, seed, evaluation, hypervolume after it), ``final.csv``,
``fronts.csv`` (every run's final non-dominated set, normalised), ``references.csv`` (the initial
structure and the paper's Table 7 structures, normalised), and ``report.md`` with: the median final
hypervolume (IQR) per optimiser; ``anytime.png`` (median hypervolume against evaluations, interquartile
band); the expected running time (ERT, evaluations summed over runs until the target or the budget,
divided by the successful runs) to hypervolume targets 25 %, 50 %, 75 %, 90 % and 95 % of the best final
hypervolume of the whole benchmark; and the final-front attainment: the hypervolume of each optimiser's
50 %-attainment surface (the empirical attainment function of its runs' final fronts, ``moocore.eaf``:
the region attained by at least half the runs) and, per reference design, the fraction of runs whose
final front weakly dominates it.

``python benchmarks/pareto_comparison.py`` (full: budget 400, 5 seeds, 2 workers per run; resumable, each
run keeps its store under ``--out/runs``) or ``--quick`` (a smoke run: nsga2 and pso, 2 seeds, budget 5,
flat ground only, one measured cycle, serial; two reference designs).
"""

from __future__ import annotations

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from hexapod_gym.app.config import DEFAULT_EXECUTOR
from hexapod_gym.app.mo_problem import HexapodMOProblem
from hexapod_gym.app.pareto_run import REFERENCE_POINT, evaluate_designs, reference_designs
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.plots import pyplot
from optimizers import minimize
from optimizers.multiobjective import hypervolume, hypervolume_trace, non_dominated

RESULTS = Path(__file__).parent / "results" / "pareto_comparison"
DEFAULT_OPTIMIZERS = ("nsga2", "nsga3", "smsemoa", "moead", "mo-random", "pso", "two-step")
QUICK_OPTIMIZERS = ("nsga2", "pso")
#: Hypervolume targets, as fractions of the best final hypervolume of the benchmark.
TARGET_FRACTIONS = (0.25, 0.5, 0.75, 0.9, 0.95)


def options_for(name: str, popsize: int) -> dict:
    if name == "two-step":
        return {"inner": "pso", "inner_options": {"popsize": popsize}}
    if name == "moead":
        return {"popsize": popsize, "n_neighbors": max(2, popsize // 4)}
    return {"popsize": popsize}


def run_all(optimizers, seeds, budget, popsize, workers, executor, out: Path, problem, scale, quiet=False):
    """Every (optimiser, seed) run; returns the anytime hypervolumes and the final fronts (normalised)."""
    ref = np.full(problem.n_objectives, REFERENCE_POINT)
    names = list(problem.objective_names)
    curves, fronts = [], []
    for name in optimizers:
        for seed in seeds:
            run_dir = out / "runs" / f"{name}-seed{seed}"
            run_dir.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            res = minimize(problem, budget, optimizer=name, options=options_for(name, popsize), seed=seed,
                           executor=executor, n_workers=workers, store=run_dir / "store.sqlite", resume=True,
                           progress=not quiet)
            F = res.history[names].to_numpy(float) / scale
            F = np.where(np.isfinite(F), F, np.inf)
            hv = hypervolume_trace(F, ref)
            curves.append(pd.DataFrame({"optimizer": name, "seed": seed, "evaluation": np.arange(1, len(hv) + 1),
                                        "hypervolume": hv}))
            ok = np.all(np.isfinite(F), axis=1)
            front = F[ok][non_dominated(F[ok])]
            fronts.append(pd.DataFrame(front, columns=names).assign(optimizer=name, seed=seed))
            if not quiet:
                print(f"{name} seed {seed}: hypervolume {hv[-1]:.4f} in {time.perf_counter() - t0:.0f} s",
                      file=sys.stderr)
    return pd.concat(curves, ignore_index=True), pd.concat(fronts, ignore_index=True)


# ---------------------------------------------------------------------------------------------- analysis
def final_table(runs: pd.DataFrame) -> pd.DataFrame:
    last = runs.groupby(["optimizer", "seed"])["hypervolume"].last()
    g = last.groupby(level="optimizer")
    table = pd.DataFrame({"median": g.median(), "q25": g.quantile(0.25), "q75": g.quantile(0.75),
                          "best": g.max(), "worst": g.min(), "runs": g.size()})
    return table.sort_values("median", ascending=False)


def ert_table(runs: pd.DataFrame, targets, budget: int) -> pd.DataFrame:
    """Expected running time to each hypervolume target (evaluations; inf: no run reached it)."""
    out = {}
    for name, grp in runs.groupby("optimizer"):
        row = {}
        for t in targets:
            spent, succ = 0.0, 0
            for _, r in grp.groupby("seed"):
                hit = np.flatnonzero(r.hypervolume.to_numpy() >= t)
                spent += hit[0] + 1 if len(hit) else budget
                succ += bool(len(hit))
            row[f"{t:.4g}"] = spent / succ if succ else math.inf
        out[name] = row
    return pd.DataFrame(out).T


def attainment_table(fronts: pd.DataFrame, references: pd.DataFrame, names) -> pd.DataFrame:
    """Per optimiser: hypervolume of its 50 %-attainment surface, and for each reference design the
    fraction of its runs whose final front weakly dominates that design."""
    import moocore

    ref = np.full(len(names), REFERENCE_POINT)
    rows = {}
    for name, grp in fronts.groupby("optimizer"):
        sets = grp.seed.to_numpy()
        _, sets = np.unique(sets, return_inverse=True)
        inside = np.all(grp[names].to_numpy() < ref, axis=1)
        row = {"hv_median_attainment": 0.0}
        if inside.any():
            eaf = moocore.eaf(grp[names].to_numpy()[inside], sets[inside] + 1, percentiles=[50])
            row["hv_median_attainment"] = hypervolume(eaf[:, :-1], ref)
        n_runs = grp.seed.nunique()
        for _, d in references.iterrows():
            point = d[names].to_numpy(float)
            hits = sum(bool(np.any(np.all(g[names].to_numpy() <= point, axis=1))) for _, g in grp.groupby("seed"))
            row[f"attains_{d.design}"] = hits / n_runs
        rows[name] = row
    return pd.DataFrame(rows).T


def plot_anytime(runs: pd.DataFrame, path: Path) -> None:
    plt = pyplot()

    fig, ax = plt.subplots(figsize=(8, 4.5), dpi=120)
    for name, grp in runs.groupby("optimizer"):
        wide = grp.pivot(index="evaluation", columns="seed", values="hypervolume")
        med, lo, hi = wide.median(axis=1), wide.quantile(0.25, axis=1), wide.quantile(0.75, axis=1)
        ax.plot(wide.index, med, lw=2, label=name)
        ax.fill_between(wide.index, lo, hi, alpha=0.15)
    ax.set_xlabel("evaluations")
    ax.set_ylabel(f"hypervolume [-] (objectives / initial, reference {REFERENCE_POINT:g})")
    ax.set_title("Anytime hypervolume: median over seeds, interquartile band")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def report(runs, fronts, references, out: Path, budget: int, config: dict, names) -> str:
    fin = final_table(runs)
    best = float(runs.groupby(["optimizer", "seed"]).hypervolume.last().max())
    targets = [f * best for f in TARGET_FRACTIONS]
    ert = ert_table(runs, targets, budget)
    att = attainment_table(fronts, references, names)
    plot_anytime(runs, out / "anytime.png")
    fin.to_csv(out / "final_table.csv")
    ert.to_csv(out / "ert.csv")
    att.to_csv(out / "attainment.csv")
    lines = [
        "# Multi-objective optimiser comparison on the Szabad(ka)-III design trade-off",
        "",
        config.get("provenance", ""),
        f"Problem: {config['problem']}; objectives {', '.join(names)} relative to the initial structure; "
        f"hypervolume reference point {REFERENCE_POINT:g} per objective. Budget {budget} evaluations per run, "
        f"population {config['popsize']}, seeds {config['seeds']}, {config['workers']} worker(s) per run.",
        "",
        "## Final hypervolume (higher is better; the initial structure alone: "
        f"{(REFERENCE_POINT - 1) ** len(names):.3g})",
        "",
        fin.to_markdown(floatfmt=".4f"),
        "",
        "![anytime hypervolume](anytime.png)",
        "",
        f"## ERT (evaluations) to hypervolume targets: {', '.join(f'{int(f * 100)} %' for f in TARGET_FRACTIONS)} "
        f"of the best final hypervolume ({best:.4f})",
        "",
        ert.to_markdown(floatfmt=".1f"),
        "",
        "## Final-front attainment: hypervolume of the 50 %-attainment surface; fraction of runs whose front "
        "weakly dominates each reference design",
        "",
        att.to_markdown(floatfmt=".3f"),
        "",
    ]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    return text


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--optimizers", nargs="+", default=None)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--budget", type=int, default=400)
    ap.add_argument("--popsize", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--executor", default=DEFAULT_EXECUTOR,
                    help=f"where the evaluations run (default {DEFAULT_EXECUTOR}: this process, --workers threads; "
                         "any executor gives the same results)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--scenario", action="append", metavar="SCENARIO",
                    help="scenario set (repeatable; default: the paper's 2·flat + uphill30 + downhill30)")
    ap.add_argument("--cycles", type=int, help="measured gait cycles per evaluation (default 3)")
    ap.add_argument("--quick", action="store_true", help="smoke run: nsga2 and pso, 2 seeds, budget 5, flat, 1 cycle")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    if args.quick:
        problem = HexapodMOProblem(["flat"], EvaluationSettings(measured_cycles=1))
        optimizers = args.optimizers or list(QUICK_OPTIMIZERS)
        budget, seeds, popsize, workers, executor = 5, range(2), 4, 1, "serial"
        desc = "flat ground only, 1 measured cycle (quick mode)"
    else:
        from hexapod_gym.scenarios import scenario_set

        problem = HexapodMOProblem(scenario_set(args.scenario or []), EvaluationSettings(measured_cycles=args.cycles))
        optimizers = args.optimizers or list(DEFAULT_OPTIMIZERS)
        budget, seeds, popsize = args.budget, range(args.seeds), args.popsize
        workers, executor = args.workers, args.executor
        desc = ("the paper's Eq. 13 set (2·flat + uphill30 + downhill30)" if not args.scenario else
                "scenarios " + " + ".join(f"{w.weight:g}·{w.name}" for w in problem.scenarios))
        desc += f", {args.cycles or 3} measured cycle(s)"
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    names = list(problem.objective_names)
    designs = reference_designs()
    if args.quick:  # the smoke run marks two of them
        designs = {k: designs[k] for k in ("initial", "paper_two_step_second_120x40")}
    values = evaluate_designs(problem, designs, executor, workers)
    scale = values["initial"]
    references = pd.DataFrame([{"design": k, **dict(zip(names, (v / scale).tolist()))} for k, v in values.items()])
    references.to_csv(args.out / "references.csv", index=False)
    runs, fronts = run_all(optimizers, list(seeds), budget, popsize, workers, executor, args.out, problem, scale,
                           quiet=args.quiet)
    runs.to_csv(args.out / "runs.csv", index=False)
    fronts.to_csv(args.out / "fronts.csv", index=False)
    runs.groupby(["optimizer", "seed"]).hypervolume.last().reset_index().to_csv(args.out / "final.csv", index=False)
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from provenance import header

    config = {"problem": desc, "seeds": list(seeds), "workers": workers, "popsize": popsize,
              "provenance": header(["benchmarks/pareto_comparison.py"] + list(sys.argv[1:] if argv is None else argv))}
    text = report(runs, fronts, references, args.out, budget, config, names)
    print(text)
    print(f"total {time.perf_counter() - t0:.0f} s; written {args.out}", file=sys.stderr)
    return runs


if __name__ == "__main__":
    main()
