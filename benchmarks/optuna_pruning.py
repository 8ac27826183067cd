"""Optuna's pruners on the hexapod problem: the running fitness after each measured cycle, reported per trial.

For each seed, one TPE study per pruner (``none``: Optuna's ``NopPruner``; ``halving``: ``SuccessiveHalvingPruner``;
``hyperband``: ``HyperbandPruner`` over the measured cycles), ``--trials`` trials of the default problem (the
paper's three scenarios, three measured cycles) through ``OptunaProblem(pruning=True)``: each trial reports the
Eq. 13 fitness of its window so far after each cycle of every scenario and stops where the pruner says.  The cost
of a trial is the physics steps it simulated (host-independent); the wall time is this host's.

Per study: the best fitness, the physics steps and wall time spent, the trials pruned, and the physics steps at
which it first reached the no-pruner study's best of the same seed (its target).  The main job's final fitness
(``benchmarks/reference/main-job/summary.json``) is named beside it: the runs are not meant to reach it.

    python benchmarks/optuna_pruning.py --out benchmarks/reference/pruning
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import optuna
import pandas as pd

from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import EvaluationSettings
from optimizers.integrations.optuna import OptunaProblem

sys.path.insert(0, str(Path(__file__).resolve().parent))
from provenance import header  # noqa: E402

HERE = Path(__file__).resolve().parent
RESULTS = HERE / "results" / "pruning"
MAIN_JOB = HERE / "reference" / "main-job" / "summary.json"


def pruner(name: str, cycles: int):
    if name == "none":
        return optuna.pruners.NopPruner()
    if name == "halving":
        return optuna.pruners.SuccessiveHalvingPruner(min_resource=1)
    if name == "hyperband":
        return optuna.pruners.HyperbandPruner(min_resource=1, max_resource=cycles)
    raise ValueError(f"pruner {name!r} is unknown; valid: none, halving, hyperband")


def study_rows(problem, name: str, seed: int, trials: int, cycles: int) -> list[dict]:
    objective = OptunaProblem(problem, pruning=True)
    study = optuna.create_study(sampler=optuna.samplers.TPESampler(seed=seed), pruner=pruner(name, cycles))
    rows, t0 = [], time.perf_counter()

    def record(study, trial):
        rows.append(dict(pruner=name, seed=seed, trial=trial.number, state=trial.state.name,
                         value=trial.value if trial.state == optuna.trial.TrialState.COMPLETE else np.nan,
                         stages=len(trial.intermediate_values), physics_steps=trial.user_attrs.get("cost", 0.0),
                         wall_s=time.perf_counter() - t0))

    study.optimize(objective, n_trials=trials, callbacks=[record])
    return rows


def summarise(trials: pd.DataFrame) -> pd.DataFrame:
    out = []
    for (name, seed), t in trials.groupby(["pruner", "seed"], sort=False):
        t = t.sort_values("trial")
        steps, best = t["physics_steps"].cumsum(), t["value"].cummin()
        target = trials[(trials.pruner == "none") & (trials.seed == seed)]["value"].min()
        hit = np.flatnonzero(best.to_numpy() <= target)
        out.append(dict(pruner=name, seed=seed, best=t["value"].min(), physics_steps=steps.iloc[-1],
                        wall_s=t["wall_s"].iloc[-1], pruned=int((t["state"] == "PRUNED").sum()), trials=len(t),
                        target=target, steps_to_target=float(steps.iloc[hit[0]]) if len(hit) else np.nan))
    return pd.DataFrame(out)


def main(argv: list[str] | None = None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--trials", type=int, default=40)
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--pruners", nargs="+", default=["none", "halving", "hyperband"])
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--quick", action="store_true", help="3 trials, 1 seed, flat ground, 2 measured cycles")
    args = ap.parse_args(argv)
    optuna.logging.set_verbosity(optuna.logging.WARNING)
    if args.quick:
        args.trials, args.seeds = 3, 1
        problem, cycles = HexapodProblem(["flat"], EvaluationSettings(measured_cycles=2)), 2
    else:
        problem, cycles = HexapodProblem(), EvaluationSettings().constants.simulation.measured_cycles
    if "none" not in args.pruners:
        args.pruners = ["none", *args.pruners]  # each seed's target
    rows = [r for seed in range(args.seeds) for name in args.pruners
            for r in study_rows(problem, name, seed, args.trials, cycles)]
    trials = pd.DataFrame(rows)
    summary = summarise(trials)
    args.out.mkdir(parents=True, exist_ok=True)
    trials.to_csv(args.out / "trials.csv", index=False)
    summary.to_csv(args.out / "summary.csv", index=False)
    by = summary.groupby("pruner", sort=False).agg(
        best_median=("best", "median"), physics_steps_median=("physics_steps", "median"),
        wall_s_median=("wall_s", "median"), pruned_median=("pruned", "median"),
        reached_target=("steps_to_target", lambda s: int(s.notna().sum())),
        steps_to_target_median=("steps_to_target", "median")).reset_index()
    full = trials[trials.pruner == "none"]["physics_steps"].median()
    main_job = json.loads(MAIN_JOB.read_text())["best_fitness"] if MAIN_JOB.exists() else None
    made = header(None if argv is None else [sys.argv[0], *argv])
    lines = ["# Optuna's pruners on the running fitness", "", made,
             f"TPE, {args.trials} trials per study, seeds 0–{args.seeds - 1}, {', '.join(args.pruners)}; "
             f"{len(problem.scenarios)} scenario(s), {cycles} measured cycles (the stages); one trial run to its end "
             f"simulates {full:,.0f} physics steps.  Target of a seed: the no-pruner study's best.", "",
             by.to_markdown(index=False, floatfmt=".4f"), "",
             "Per study:", "", summary.to_markdown(index=False, floatfmt=".4f"), ""]
    if main_job is not None:
        lines += [f"The main job's final fitness, 1200 evaluations of two-step PSO: {main_job:.4f}.", ""]
    (args.out / "report.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return summary


if __name__ == "__main__":
    main()
