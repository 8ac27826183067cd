"""Does screening at cheaper fidelity levels pay?  Physics steps and wall time to the main job's final fitness.

Each strategy runs on the hexapod problem at the default level (``HexapodProblem()``: Eq. 13, the converged step) for
each seed, and after every generation the run's best fitness (at the default level: the history holds that level
only) is compared with the target, the main job's final fitness (``benchmarks/reference/main-job/summary.json``).
The cost to the target is counted in simulated physics steps (the history's and, for ``mf-halving``, its screening
evaluations' at the cheaper levels) and in wall time.  Every run has the same cost budget, the physics steps of the
main job's whole run (its shipped history's, ``--step-budget``), and at most ``--budget`` evaluations at the default
level: a run that reaches neither the target nor a cheaper cost than the main job's within it could not have paid, and
reports what it spent and the best it reached.  Strategies: ``main-job``, the main job's own optimiser and options (its
``config.json``: two-step with a PSO inside), and ``mf-halving`` (:mod:`optimizers.multi_fidelity`) over the named
levels.

Outputs (``--out``): ``generations.csv`` (one row per strategy, seed and generation, kept as each run ends),
``settings.json``, ``runs.csv`` and ``report.md``.  An interrupted benchmark resumes: a run already in
``generations.csv`` under the same settings is not run again (its wall time is its own run's).
``python benchmarks/multi_fidelity.py`` (5 seeds, the main job's budget: hours of CPU), ``--seeds``, ``--budget``
(evaluations at the default level, per run), ``--strategies``; ``--quick``: one seed, the ``medium`` level as the
problem's own (``low`` screens it), tiny budgets — a test that the table is made, not a measurement.
"""

from __future__ import annotations

import argparse
import json
import os
import shlex
import sys
import time
from pathlib import Path

import pandas as pd

from hexapod_gym.app.problem import HexapodProblem
from optimizers import Problem, minimize

from provenance import header

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "benchmarks" / "results" / "multi_fidelity"
MAIN_JOB = ROOT / "benchmarks" / "reference" / "main-job"
#: mf-halving's options: 27 candidates a generation, the best third kept at each level (low → medium → converged).
MF_OPTIONS = {"popsize": 27, "eta": 3}


def strategies(quick: bool, workers: int = 1) -> dict[str, tuple[str, dict]]:
    """Each strategy's optimiser and options; ``workers``: the threads of mf-halving's screening, as many as the
    run's evaluations get."""
    config = json.loads((MAIN_JOB / "config.json").read_text())
    main_job = (config["optimizer"], config["options"])
    if quick:
        main_job = ("two-step", {"inner": "pso", "inner_options": {"popsize": 2}, "top_k": 2})
    halving = {"popsize": 3, "eta": 3} if quick else MF_OPTIONS
    return {"main-job": main_job, "mf-halving": ("mf-halving", {**halving, "threads": workers})}


def one_run(problem, name: str, optimizer: str, options: dict, budget: int, seed: int, target: float,
            step_budget: int | None = None, progress=lambda rows: None, workers: int = 1) -> list[dict]:
    """One run, stopped at the target or after the generation whose physics steps (history and screening) reach
    ``step_budget``: a row per generation (evaluations, best, physics steps and wall time so far); ``progress(rows)``
    after each generation.  ``workers``: the threads of each generation's evaluations (``executor="batched"``)."""
    rows, start, counted = [], time.perf_counter(), Counted(problem)

    def record(info) -> bool:
        screening = int(info.optimizer.report().get("screening", {}).get("physics_steps", 0))
        rows.append({"strategy": name, "seed": seed, "generation": info.generation, "evaluations": info.n_evaluations,
                     "best": info.best_fitness, "wall_s": time.perf_counter() - start,
                     "history_physics_steps": counted.steps, "screening_physics_steps": screening,
                     "physics_steps": counted.steps + screening})
        progress(rows)
        spent = step_budget is not None and rows[-1]["physics_steps"] >= step_budget
        return info.best_fitness <= target or spent  # reached, or as costly as the main job: the run stops

    minimize(counted, budget, optimizer=optimizer, options=options, seed=seed, executor="batched", n_workers=workers,
             progress=False, callback=record)
    return rows


class Counted(Problem):
    """``base`` as it is, counting the physics steps of the evaluations ``minimize`` asks of it."""

    def __init__(self, base):
        self.base, self.space, self.steps = base, base.space, 0

    def evaluate_batch(self, points, *, threads: int = 1):
        out = self.base.evaluate_batch(points, threads=threads)
        self.steps += int(sum(ev.objectives["physics_steps"] for ev in out))
        return out

    @property
    def fidelities(self):
        return self.base.fidelities

    def at_fidelity(self, name):
        return self.base.at_fidelity(name)  # the screening's steps: counted by the plugin

    def parameters(self, x):
        return self.base.parameters(x)

    def describe(self):
        return self.base.describe()


def shipped_run(path: Path, target: float) -> dict:
    """The main job's own run from its shipped history (seed 0): the evaluations and wall time to the target; its
    physics steps where the history records them (a history made before the column: NaN)."""
    history = pd.read_csv(path)
    best = history["fitness"].cummin()
    hit = best[best <= target]
    at = int(hit.index[0]) if len(hit) else len(history) - 1
    steps = history["physics_steps"].iloc[: at + 1].sum() if "physics_steps" in history else float("nan")
    return {"strategy": "main-job (shipped history)", "seed": 0, "reached": bool(len(hit)),
            "stopped": "target" if len(hit) else "evaluation budget", "evaluations": at + 1,
            "physics_steps": steps, "screening_physics_steps": 0, "wall_s": float(history["wall_time_s"].iloc[at]),
            "best": float(best.iloc[at])}


def planned_steps(problem) -> int:
    """The physics steps of one evaluation of ``problem`` whose every scenario completes (a fall costs less)."""
    sim = problem.settings.constants.simulation
    cycles = problem.settings.measured_cycles or sim.measured_cycles
    return len(problem.scenarios) * round((sim.settle_s + (sim.warmup_cycles + cycles) * sim.cycle_period_s)
                                          / sim.timestep)


def at_equal_steps(runs: pd.DataFrame, path: Path, per_evaluation: int) -> list[str]:
    """For each run, the main job's best (shipped history) after the evaluations its physics steps bought at least:
    an evaluation costs at most ``per_evaluation`` steps, so within those steps it had made ⌊steps / per⌋ or more."""
    best = pd.read_csv(path)["fitness"].cummin()
    lines = []
    for r in runs[runs.strategy != "main-job (shipped history)"].itertuples():
        n = int(r.physics_steps // per_evaluation)
        at = min(n, len(best))
        if n >= 1:
            lines.append(f"- {r.strategy} seed {r.seed}: best {r.best:.4f} after {int(r.physics_steps):,} physics "
                         f"steps; within as many steps the main job had made at least {n} evaluations "
                         f"(≤ {per_evaluation:,} steps each), its best after {at}: {best.iloc[at - 1]:.4f}")
    return lines


def runs_table(gens: pd.DataFrame, target: float, budget: int, step_budget: int | None = None) -> pd.DataFrame:
    out = []
    for (name, seed), g in gens.groupby(["strategy", "seed"], sort=False):
        hit = g[g.best <= target]
        row = hit.iloc[0] if len(hit) else g.iloc[-1]
        stopped = ("target" if len(hit) else "physics-step budget"
                   if step_budget is not None and row.physics_steps >= step_budget else
                   "evaluation budget" if row.evaluations >= budget else "interrupted")
        out.append({"strategy": name, "seed": seed, "reached": bool(len(hit)), "stopped": stopped,
                    "evaluations": int(row.evaluations),
                    "physics_steps": int(row.physics_steps),
                    "screening_physics_steps": int(row.screening_physics_steps),
                    "wall_s": float(row.wall_s), "best": float(g.best.min())})
    return pd.DataFrame(out)


def report(runs: pd.DataFrame, head: str, target: float, budget: int, step_budget: int | None, problem_text: str,
           extra=(), reduced=(), workers: int = 1) -> str:
    cost = (f", or after the generation whose physics steps reach {step_budget:,} (the main job's whole run)"
            if step_budget is not None else "")
    lines = [f"# Multi-fidelity: physics steps and wall time to the main job's final fitness {target:.4f}", "", head,
             f"Problem: {problem_text}; each run stops at the target, at {budget} evaluations at that level{cost}.  "
             "Physics steps: the history's and the screening's (mf-halving's evaluations at the cheaper levels); "
             f"wall time on this host, {workers} thread(s) per run.  A run that did not reach the target shows what "
             "it spent and the best it reached.",
             *([""] + [f"**Reduced run**: {'; '.join(reduced)}."] if reduced else []), "",
             "| strategy | seed | reached | stopped at | evaluations | physics steps | of which screening | wall s "
             "| best |",
             "|---|---|---|---|---|---|---|---|---|"]
    for r in runs.itertuples():
        steps = "not recorded" if pd.isna(r.physics_steps) else f"{int(r.physics_steps):,}"
        lines.append(f"| {r.strategy} | {r.seed} | {'yes' if r.reached else 'no'} | {r.stopped} | {r.evaluations} | "
                     f"{steps} | {r.screening_physics_steps:,} | {r.wall_s:.0f} | {r.best:.4f} |")
    lines += ["", "| strategy | runs reaching the target | median physics steps (those runs) | median wall s "
                  "(those runs) | median best (all runs) |",
              "|---|---|---|---|---|"]
    for name, g in runs.groupby("strategy", sort=False):
        hit = g[g.reached]
        steps = hit.physics_steps.dropna()
        lines.append(f"| {name} | {len(hit)} of {len(g)} | "
                     f"{f'{steps.median():,.0f}' if len(steps) else '—'} | "
                     f"{f'{hit.wall_s.median():.0f}' if len(hit) else '—'} | {g.best.median():.4f} |")
    if extra:
        lines += ["", "At equal physics steps:", "", *extra]
    return "\n".join(lines) + "\n"


def resumed(out: Path, settings: dict) -> list[dict]:
    """The per-generation rows of the runs ``out`` already holds under ``settings`` (none if it holds no record); a
    record made under other settings is refused: its runs are not this benchmark's."""
    record, kept = out / "generations.csv", out / "settings.json"
    if not record.exists():
        return []
    if not kept.exists() or json.loads(kept.read_text()) != settings:
        raise SystemExit(f"multi_fidelity.py: --out {out} holds runs made under other settings ({kept.name}); give "
                         f"another --out or remove {record.name} there")
    return pd.read_csv(record).to_dict("records")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--seeds", type=int, nargs="+", default=[0, 1, 2, 3, 4])
    ap.add_argument("--budget", type=int, help="evaluations at the problem's level per run (default: the main job's)")
    ap.add_argument("--step-budget", type=int, help="physics steps per run, screening included; a run stops after the "
                    "generation that reaches them (default: the main job's whole run, from its shipped history; "
                    "--quick: none)")
    ap.add_argument("--strategies", nargs="+", choices=("main-job", "mf-halving"), default=["main-job", "mf-halving"])
    ap.add_argument("--shipped", action="store_true", help="add the main job's own run (seed 0) from its shipped "
                                                              "history (benchmarks/reference/main-job/history.csv)")
    ap.add_argument("--workers", type=int, default=2, help="threads per run, for its evaluations and mf-halving's "
                    "screening (default 2, as the main job's run; the results do not depend on them)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--quick", action="store_true", help="one seed, the medium level as the problem's, tiny budgets")
    ap.add_argument("--report-from", type=Path, metavar="CSV", help="make runs.csv and report.md from the "
                    "per-generation record of runs (generations.csv, or partial.csv of a run that was stopped), "
                    "no simulation")
    args = ap.parse_args(argv)
    summary = json.loads((MAIN_JOB / "summary.json").read_text())
    history = pd.read_csv(MAIN_JOB / "history.csv")
    target = float(summary["best_fitness"])
    budget = args.budget if args.budget is not None else (5 if args.quick else int(summary["budget"]))
    if budget < 1:
        ap.error(f"--budget must be a whole number ≥ 1; got {budget}")
    step_budget = args.step_budget
    if step_budget is None and not args.quick and "physics_steps" in history:
        step_budget = int(history["physics_steps"].sum())
    if step_budget is not None and step_budget < 1:
        ap.error(f"--step-budget must be a whole number ≥ 1; got {step_budget}")
    if args.workers < 1:
        ap.error(f"--workers must be a whole number ≥ 1; got {args.workers}")
    seeds = args.seeds[:1] if args.quick else args.seeds
    problem = HexapodProblem(fidelity="medium") if args.quick else HexapodProblem()
    problem_text = ("the medium level (quick: not the main job's problem)" if args.quick else
                    "HexapodProblem() at its default level, converged (implicitfast 0.5 ms, 3 measured cycles, "
                    "Eq. 13's set)")
    table = strategies(args.quick, args.workers)
    args.out.mkdir(parents=True, exist_ok=True)
    settings = {"problem": problem_text, "target": target, "budget": budget, "step_budget": step_budget,
                "workers": args.workers,
                "strategies": {name: list(table[name]) for name in args.strategies}}
    rows = []
    if args.report_from is not None:  # the run's own provenance, where its report is beside the record
        rows, seeds = pd.read_csv(args.report_from).to_dict("records"), []
        old = args.report_from.parent / "report.md"
        made = [line for line in old.read_text().splitlines()[:6] if line.startswith("- ")] if old.exists() else []
        head = "\n".join(made) + "\n" if made else header()
        command = " ".join(shlex.quote(a) for a in [os.path.relpath(sys.argv[0]), *sys.argv[1:]])
        head += (f"- report re-made from the per-generation record `{args.report_from.name}` ({len(rows)} "
                 f"generations): `python {command}`\n")
    else:
        head = header()
        rows = resumed(args.out, settings)
        (args.out / "settings.json").write_text(json.dumps(settings, indent=1) + "\n")
    full = int(summary["budget"])
    shipped_steps = "physics_steps" in history
    reduced = [text for text, applies in (
        (f"{len(args.seeds)} seed(s) ({', '.join(map(str, args.seeds))}) of the protocol's 5", len(args.seeds) < 5),
        (f"a budget of {budget} evaluations, not the main job's {full}", budget < full),
        ("the main job's optimiser not re-run" + (": its shipped seed-0 run stands for it (its wall time that of its "
                                                  "own run, batched on 2 threads)" + (
                                                      "" if shipped_steps else ", and its history predates the "
                                                      "physics-step column") if args.shipped else ""),
         "main-job" not in args.strategies)) if applies and not args.quick]
    done_runs = {(r["strategy"], r["seed"]) for r in rows}
    for seed in seeds:
        for name in args.strategies:
            if (name, seed) in done_runs:
                print(f"{name} seed {seed}: kept from {args.out / 'generations.csv'}", flush=True)
                continue
            optimizer, options = table[name]
            done = list(rows)
            rows += one_run(problem, name, optimizer, options, budget, seed, target, step_budget,
                            lambda own, done=done: pd.DataFrame(done + own).to_csv(args.out / "partial.csv",
                                                                                   index=False), args.workers)
            pd.DataFrame(rows).to_csv(args.out / "generations.csv", index=False)  # kept as each run ends
            print(f"{name} seed {seed}: done", flush=True)
    wanted = [(name, seed) for seed in seeds for name in args.strategies] if args.report_from is None else None
    gens = pd.DataFrame(rows)
    if wanted is not None and len(gens):  # this benchmark's runs only, in its order
        gens = pd.concat([gens[(gens.strategy == n) & (gens.seed == k)] for n, k in wanted], ignore_index=True)
    runs = runs_table(gens, target, budget, step_budget) if len(gens) else pd.DataFrame()
    if args.shipped:
        runs = pd.concat([pd.DataFrame([shipped_run(MAIN_JOB / "history.csv", target)]), runs], ignore_index=True)
    runs.to_csv(args.out / "runs.csv", index=False)
    extra = at_equal_steps(runs, MAIN_JOB / "history.csv", planned_steps(HexapodProblem())) if args.shipped else ()
    text = report(runs, head, target, budget, step_budget, problem_text, extra, reduced, args.workers)
    (args.out / "report.md").write_text(text)
    print(text)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
