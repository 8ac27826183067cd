"""Optimiser comparison on the paper's 3-scenario problem, reported the way the black-box community does.

Optimisers (default: ``DEFAULT_OPTIMIZERS``, listed by ``--help``) × seeds × one fixed budget on
``HexapodProblem()`` (2·flat + Uphill30 + Downhill30, Eq. 13; the initial structure scores 12).  Cost is
counted in evaluations.  Every run keeps its own resumable store under ``--out``, so an interrupted
benchmark continues where it stopped.  Outputs (in ``--out``):

* ``runs.csv`` — tidy: optimiser, seed, evaluation, fitness, best-so-far;
* ``final.csv`` — one row per run: its final best fitness (its best parameters and the optimiser's report
  are in ``runs/<optimizer>-seed<k>/best.json``);
* ``iohprofiler/`` — the runs in IOHanalyzer's format (a ``.json`` index and a ``.dat`` file per optimiser),
  written by ioh's own ``Analyzer`` logger replaying each run's evaluations (needs the ``ioh`` extra);
* ``report.md`` with ``fixed_budget.png`` (median best-so-far, interquartile band), ``ecdf.png`` (ECDF of
  runtimes over the targets), the expected running time (ERT) to each target, the pairwise win-rate
  matrix, the table of final fitness (median, IQR) and, for two-step against PSO, the spread of the best
  parameters across seeds (paper §5.3's claim).

Constrained optimisers (:data:`CONSTRAINED_OPTIMIZERS`, run by default beside the others) are told the premises as
constraint values (``HexapodProblem.constraint_names``) and rank feasible designs first; ``runs.csv``'s
``feasible`` column says for every evaluation of every run whether it held them all.

``python benchmarks/optimizer_comparison.py`` (full: budget 600, 5 seeds, 2 workers per run) or
``--quick`` (a tiny smoke run on one scenario with one measured cycle).
"""

from __future__ import annotations

import argparse
import json
import math
import shutil
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from hexapod_gym.app.config import DEFAULT_EXECUTOR
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import PARAMETERS
from hexapod_gym.plots import pyplot
from optimizers import minimize

RESULTS = Path(__file__).parent / "results" / "optimizer_comparison"
#: Optimisers that read the problem's constraints: pymoo's GA with the premises as ``G``.
CONSTRAINED_OPTIMIZERS = ("cga",)
DEFAULT_OPTIMIZERS = ("pso", "cmaes", "ga", "two-step", "random", "ng:NGOpt", "ng:DE", "optuna:TPESampler",
                      "optuna:CmaEsSampler") + CONSTRAINED_OPTIMIZERS


def options_for(name: str, popsize: int) -> dict:
    if name in ("pso", "ga", "random", "cga"):
        return {"popsize": popsize}
    if name == "two-step":
        return {"inner": "pso", "inner_options": {"popsize": popsize}}
    if name.startswith("ng:") or name == "optuna:TPESampler":
        return {"popsize": popsize}
    return {}  # cmaes, optuna:CmaEsSampler: their own default population 4 + 3 ln d


def run_all(optimizers, seeds, budget, popsize, workers, executor, out: Path, problem, quiet=False,
            positions: dict | None = None) -> pd.DataFrame:
    """The tidy table of all runs; ``positions[(optimizer, seed)]`` receives each run's evaluated points."""
    rows = []
    # seed-major: an interrupted benchmark has every optimiser's first seeds (comparable), not some optimisers' all
    for seed in seeds:
        for name in optimizers:
            run_dir = out / "runs" / f"{name.replace(':', '_')}-seed{seed}"
            run_dir.mkdir(parents=True, exist_ok=True)
            t0 = time.perf_counter()
            res = minimize(problem, budget, optimizer=name, options=options_for(name, popsize), seed=seed,
                           executor=executor, n_workers=workers, store=run_dir / "store.sqlite", resume=True,
                           progress=not quiet)
            f = res.history["fitness"].to_numpy(float)
            if positions is not None:
                positions[(name, seed)] = res.history[list(problem.space.names)].to_numpy(float)
            rows.append(pd.DataFrame({"optimizer": name, "seed": seed, "evaluation": np.arange(1, len(f) + 1),
                                      "fitness": f, "best_so_far": np.minimum.accumulate(f),
                                      "feasible": (res.history["feasible"].to_numpy(float) if "feasible" in
                                                   res.history else np.nan)}))
            best = dict(res.best_parameters)
            (run_dir / "best.json").write_text(json.dumps({"best_fitness": res.best_fitness, "best_parameters": best,
                                                           "report": res.extra}, indent=1, default=float))
            if not quiet:
                print(f"{name} seed {seed}: best {res.best_fitness:.4f} in {time.perf_counter() - t0:.0f} s",
                      file=sys.stderr)
    order = {name: i for i, name in enumerate(optimizers)}
    rows.sort(key=lambda frame: (order[frame["optimizer"].iat[0]], frame["seed"].iat[0]))
    return pd.concat(rows, ignore_index=True)


# ---------------------------------------------------------------------------------------------- analysis
def final_table(runs: pd.DataFrame) -> pd.DataFrame:
    last = runs.groupby(["optimizer", "seed"])["best_so_far"].last().reset_index()
    g = last.groupby("optimizer")["best_so_far"]
    table = pd.DataFrame({"median": g.median(), "q25": g.quantile(0.25), "q75": g.quantile(0.75),
                          "best": g.min(), "worst": g.max(), "runs": g.size()})
    table["IQR"] = table.q75 - table.q25
    if "feasible" in runs:  # share of the runs whose best design holds every premise (constraint values <= 0)
        best_rows = runs.loc[runs.groupby(["optimizer", "seed"])["fitness"].idxmin()]
        table["best feasible"] = best_rows.groupby("optimizer")["feasible"].mean()
    return table.sort_values("median")


def initial_fitness(problem) -> float:
    """The initial structure's fitness on ``problem``'s scenario set: 3 per scenario times its weight (12 on
    Eq. 13), computed from the problem's own normalisation.  Not the runs' first evaluation: the search starts
    from the initial structure clipped into the box (it lies outside for three parameters), which scores less."""
    from hexapod_gym.fitness import reference_objectives, scenario_fitness, weighted_fitness

    fits = {}
    for ws in problem.scenarios:
        ref = reference_objectives(ws.scenario, problem.settings)
        fits[ws.name] = scenario_fitness(ref, ref, problem.settings)
    return weighted_fitness(problem.scenarios, fits)


def targets_from(runs: pd.DataFrame, n: int = 5, initial: float = 12.0) -> list[float]:
    """Targets between the initial structure's fitness and the best final value seen, evenly spaced."""
    best = runs.best_so_far.min()
    top = min(initial, runs.groupby(["optimizer", "seed"]).best_so_far.first().median())
    return [float(t) for t in np.linspace(top, best, n + 2)[1:-1]]


def runtime_to_target(curve: np.ndarray, target: float) -> float:
    hit = np.nonzero(curve <= target)[0]
    return float(hit[0] + 1) if len(hit) else math.inf


def ert_table(runs: pd.DataFrame, targets, budget: int) -> pd.DataFrame:
    """Expected running time: (evaluations of all runs until the target or the budget) / successful runs."""
    out = {}
    for name, grp in runs.groupby("optimizer"):
        row = {}
        for t in targets:
            spent, succ = 0.0, 0
            for _, r in grp.groupby("seed"):
                rt = runtime_to_target(r.best_so_far.to_numpy(), t)
                spent += rt if math.isfinite(rt) else budget
                succ += math.isfinite(rt)
            row[f"{t:.3f}"] = spent / succ if succ else math.inf
        out[name] = row
    return pd.DataFrame(out).T


def win_rates(runs: pd.DataFrame) -> pd.DataFrame:
    """P(final of A < final of B) over all pairs of runs (ties count one half)."""
    last = runs.groupby(["optimizer", "seed"]).best_so_far.last()
    names = sorted(last.index.get_level_values(0).unique())
    m = pd.DataFrame(index=names, columns=names, dtype=float)
    for a in names:
        for b in names:
            fa, fb = last[a].to_numpy(), last[b].to_numpy()
            cmp = (fa[:, None] < fb[None, :]) + 0.5 * (fa[:, None] == fb[None, :])
            m.loc[a, b] = cmp.mean() if a != b else np.nan
    return m


def parameter_spread(out: Path, names=("pso", "two-step")) -> pd.DataFrame:
    """Std across seeds of each best parameter, in units of its search-box width (paper §5.3)."""
    rows = {}
    for name in names:
        vals = []
        for p in sorted((out / "runs").glob(f"{name}-seed*/best.json")):
            best = json.loads(p.read_text())["best_parameters"]
            vals.append([(best[q.name] - q.lower) / (q.upper - q.lower) for q in PARAMETERS])
        if len(vals) >= 2:
            rows[name] = pd.Series(np.std(vals, axis=0, ddof=1), index=[q.name for q in PARAMETERS])
    return pd.DataFrame(rows)


def plot_fixed_budget(runs: pd.DataFrame, path: Path, initial: float) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    for name, grp in runs.groupby("optimizer"):
        piv = grp.pivot(index="evaluation", columns="seed", values="best_so_far")
        med, lo, hi = piv.median(axis=1), piv.quantile(0.25, axis=1), piv.quantile(0.75, axis=1)
        line, = ax.plot(piv.index, med, label=name)
        ax.fill_between(piv.index, lo, hi, color=line.get_color(), alpha=0.15)
    ax.axhline(initial, color="k", ls="--", lw=0.8, label=f"initial structure ({initial:g})")
    ax.set_xlabel("evaluations")
    ax.set_ylabel("best multi-scenario fitness so far (Eq. 13) [-]")
    ax.set_title("Fixed-budget view: median and interquartile range over seeds")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def plot_ecdf(runs: pd.DataFrame, targets, budget: int, path: Path) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(8, 5), dpi=110)
    evals = np.unique(np.geomspace(1, budget, 200).astype(int))
    for name, grp in runs.groupby("optimizer"):
        rts = [runtime_to_target(r.best_so_far.to_numpy(), t) for _, r in grp.groupby("seed") for t in targets]
        rts = np.array(rts)
        ax.step(evals, [(rts <= e).mean() for e in evals], where="post", label=name)
    ax.set_xscale("log")
    ax.set_xlabel("evaluations (log scale)")
    ax.set_ylabel("fraction of (run, target) pairs reached [-]")
    ax.set_title(f"ECDF of runtimes over {len(targets)} targets")
    ax.grid(alpha=0.3, which="both")
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def write_iohprofiler(runs: pd.DataFrame, out: Path, problem, positions: dict, function_name: str) -> bool:
    """IOHanalyzer's format, written by ioh's ``Analyzer``: each run's evaluations replayed in order.

    Per optimiser a folder with a ``.json`` index and a ``.dat`` file (one run per seed); the evaluations
    are not repeated, only logged.  Returns ``False`` (and writes nothing) when ``ioh`` is not installed.
    """
    try:
        import ioh

        from optimizers.integrations.ioh import IOHProblem
    except ImportError:
        print("ioh is not installed (pip install 'hexapod-gym[ioh]'): no IOHanalyzer export", file=sys.stderr)
        return False
    root = out / "iohprofiler"
    if root.exists():  # ioh's logger would write beside an old export (as pso-1/, …)
        shutil.rmtree(root)
    for name, grp in runs.groupby("optimizer"):
        adapter = IOHProblem(problem, name=function_name)
        logger = ioh.logger.Analyzer(root=str(root), folder_name=name.replace(":", "_"), algorithm_name=name,
                                     algorithm_info="hexapod-gym optimizer comparison")
        adapter.attach_logger(logger)
        for seed, r in grp.groupby("seed"):
            adapter.replay(pd.DataFrame(positions[(name, seed)], columns=list(problem.space.names))
                           .assign(fitness=r.fitness.to_numpy(float)))
        logger.close()
    return True


def report(runs: pd.DataFrame, out: Path, budget: int, config: dict) -> str:
    initial = float(config["initial_fitness"])
    targets = targets_from(runs, initial=initial)
    fin = final_table(runs)
    ert = ert_table(runs, targets, budget)
    wins = win_rates(runs)
    spread = parameter_spread(out)
    plot_fixed_budget(runs, out / "fixed_budget.png", initial)
    plot_ecdf(runs, targets, budget, out / "ecdf.png")
    fin.to_csv(out / "final_table.csv")
    ert.to_csv(out / "ert.csv")
    wins.to_csv(out / "win_rates.csv")
    if not spread.empty:
        spread.to_csv(out / "parameter_spread.csv")
    lines = [
        "# Optimiser comparison on the Szabad(ka)-III 3-scenario problem",
        "",
        config.get("provenance", ""),
        f"Problem: {config['problem']}. Budget {budget} evaluations per run, seeds {config['seeds']}, "
        f"{config['workers']} worker(s) per run.",
        "",
        f"## Final best fitness (lower is better; the initial structure scores {initial:g})",
        "",
        fin.to_markdown(floatfmt=".4f"),
        "",
        "`best feasible`: the share of the runs whose best design holds every premise (no fall, no IK clamp, "
        "the drives follow the trajectory, enough progress).",
        "",
        "## Fixed-budget curves",
        "",
        "![fixed budget](fixed_budget.png)",
        "",
        f"## Expected running time (evaluations) to each target; targets {', '.join(f'{t:.3f}' for t in targets)}",
        "",
        ert.to_markdown(floatfmt=".1f"),
        "",
        "![ECDF](ecdf.png)",
        "",
        "## Pairwise win rate: P(final of row < final of column)",
        "",
        wins.to_markdown(floatfmt=".2f"),
        "",
    ]
    if not spread.empty:
        lines += ["## Spread of the best parameters across seeds (std in search-box widths)", "",
                  spread.to_markdown(floatfmt=".3f"), "",
                  "Mean over parameters: " + ", ".join(f"{k} {v:.3f}" for k, v in spread.mean().items()), ""]
    text = "\n".join(lines)
    (out / "report.md").write_text(text)
    return text


def main(argv=None):
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--optimizers", nargs="+", default=list(DEFAULT_OPTIMIZERS), metavar="NAME",
                    help="registered optimisers to compare (default: " + " ".join(DEFAULT_OPTIMIZERS)
                         + "; of them told the constraints: " + " ".join(CONSTRAINED_OPTIMIZERS) + ")")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--budget", type=int, default=600)
    ap.add_argument("--popsize", type=int, default=20)
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--executor", default=DEFAULT_EXECUTOR,
                    help=f"where the evaluations run (default {DEFAULT_EXECUTOR}: this process, --workers threads; "
                         "any executor gives the same results)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--quick", action="store_true", help="tiny: budget 10, 2 seeds, flat only, 1 measured cycle")
    ap.add_argument("--quiet", action="store_true")
    args = ap.parse_args(argv)
    if args.quick:
        problem = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=1))
        budget, seeds, popsize = 10, range(2), 4
        desc = "flat ground only, 1 measured cycle (quick mode)"
    else:
        problem = HexapodProblem()
        budget, seeds, popsize = args.budget, range(args.seeds), args.popsize
        desc = "the paper's Eq. 13 set (2·flat + uphill30 + downhill30), 3 measured cycles"
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()
    positions: dict = {}
    runs = run_all(args.optimizers, list(seeds), budget, popsize, args.workers, args.executor, args.out, problem,
                   quiet=args.quiet, positions=positions)
    runs.to_csv(args.out / "runs.csv", index=False)
    last = runs.groupby(["optimizer", "seed"]).best_so_far.last().reset_index()
    last.to_csv(args.out / "final.csv", index=False)
    write_iohprofiler(runs, args.out, problem, positions, "szabadka3_flat_quick" if args.quick else "szabadka3_eq13")
    sys.path.insert(0, str(Path(__file__).resolve().parent))
    from provenance import header

    config = {"problem": desc, "seeds": list(seeds), "workers": args.workers,
              "initial_fitness": initial_fitness(problem),
              "provenance": header(["benchmarks/optimizer_comparison.py"] + list(sys.argv[1:] if argv is None
                                                                                 else argv))}
    text = report(runs, args.out, budget, config)
    print(text)
    print(f"total {time.perf_counter() - t0:.0f} s; written {args.out}", file=sys.stderr)
    return runs


if __name__ == "__main__":
    main()
