"""``hexapod-gym pareto``: the design trade-off as a Pareto front, and its run directory.

The problem is :class:`hexapod_gym.app.mo_problem.HexapodMOProblem` (Eq. 12's energy, rotation and torque terms
as a vector, combined over the scenario set with Eq. 13's weights); the default optimiser NSGA-II.  The
objectives are reported **relative to the initial structure**: ``F̂_o = F_o / F_o(initial)`` (1 = as the
paper's initial structure, 0.8 = 20 % better), the normalisation of Eq. 12 carried to the vector.
Hypervolumes use the reference point :data:`REFERENCE_POINT` ``= (1.1, …)`` in that scaling: the region
of designs at most 10 % worse than the initial structure in every objective (the initial structure alone
scores ``0.1^m``).

A run directory holds::

    config.json              what was asked (optimiser, options, budget, seed, scenarios, objectives) — read by --resume
    store.sqlite             every evaluation as it completed, and the optimiser's checkpoints
    history.csv, history.parquet
    front.csv, front.parquet the non-dominated set: evaluation, every parameter by name, F_o and F̂_o, fitness
    hypervolume.csv          the front's hypervolume after each evaluation (F̂, reference point above)
    references.csv           initial structure, the paper's six Table 7 structures and (--optimum) the scalar
                             Eq. 12 optimum: their objectives and whether the front dominates them
    summary.json             budget, seed, front size, final hypervolume, the picked designs, versions, wall time
    hypervolume.png          hypervolume against evaluations
    front.png                pairwise scatter of the front with the reference structures and picked designs
    design_<pick>.png        renders of the picked designs (flat ground, 1 s in): least energy, least rotation
                             (the first two objectives), and the knee
                             (``optimizers.multiobjective.knee_point``: the front point nearest the ideal point
                             after scaling each objective to [0, 1] over the front)

Parquet files are written when ``pyarrow`` is importable.
"""

from __future__ import annotations

import dataclasses
import datetime as _dt
import json
from pathlib import Path

import numpy as np
import pandas as pd

from optimizers import registry
from optimizers.executors import make_backend
from optimizers.minimize import FEASIBLE_COLUMN
from optimizers.multiobjective import (
    dominates,
    hypervolume,
    hypervolume_trace,
    knee_point,
    non_dominated,
    recorded_vector,
)

from ..fitness import EvaluationSettings
from ..morphology import PARAMETER_NAMES, TABLE7_COLUMNS, Morphology, paper_optimum
from ..morphology_io import load_morphology_file
from ..objectives import flags_text
from ..plots import pyplot
from ..render import snapshot
from ..scenarios import scenario_set
from ..study import load_study
from .config import ParetoConfig
from .mo_problem import EQ12_OBJECTIVES, MO_OBJECTIVES, HexapodMOProblem
from .rundir import (
    json_default,
    versions,
)
from .runs import claim_run_dir, minimize_in_run_dir, resolve_config, resumed_run
from .study import study_problem

__all__ = ["run_pareto", "write_pareto_outputs", "reference_designs", "evaluate_designs", "DEFAULT_BUDGET",
           "DEFAULT_OPTIMIZER", "REFERENCE_POINT"]

#: Default optimiser of ``pareto``.
DEFAULT_OPTIMIZER = "nsga2"
#: Default budget, 30 generations of 40: the main job's budget on the same three simulations per evaluation, so
#: both runs cost about the same (the multi-objective bookkeeping costs milliseconds per generation).
DEFAULT_BUDGET = 1200
#: Hypervolume reference point per objective, relative to the initial structure (module docstring).
REFERENCE_POINT = 1.1


def _config(args: ParetoConfig, study=None) -> dict:
    asked = dataclasses.replace(args, optimizer=args.optimizer or DEFAULT_OPTIMIZER,
                                budget=args.budget if args.budget is not None else DEFAULT_BUDGET)
    config = resolve_config(asked, study)  # validates optimiser, budget, population, workers, executor, scenarios
    objectives = list(args.objectives or EQ12_OBJECTIVES)
    if not _valid_objectives(objectives):
        raise ValueError(f"--objective: give two or more distinct names of {', '.join(MO_OBJECTIVES)}; "
                         f"got {objectives}")
    optimum = None
    if args.optimum:
        load_morphology_file(args.optimum)  # a bad file fails now, not after the run
        optimum = str(Path(args.optimum).resolve())
    config.pop("paper", None)
    if getattr(args, "constraints", False):
        takes = getattr(registry.factory(config["optimizer"]), "options", {})
        if "constraints" not in takes:
            raise ValueError(f"--constraints: optimizer {config['optimizer']!r} does not read constraints; valid: "
                             f"nsga2, nsga3, smsemoa, moead")
        config["options"] = {**config["options"], "constraints": True}
    return {**config, "objectives": objectives, "optimum": optimum}


def run_pareto(args: ParetoConfig) -> dict:
    """Run (or resume) the multi-objective optimisation ``args`` describes; write the run directory; return the
    summary.  Everything is checked before the run directory is made; a start that fails before its first
    evaluation leaves nothing behind."""
    if not isinstance(args, ParetoConfig):
        raise ValueError(f"run_pareto takes a ParetoConfig, got {type(args).__name__} {args!r:.80}")
    if args.resume:
        given = [flag for flag, value in (("--optimizer", args.optimizer), ("--inner", args.inner),
                                          ("--population", args.population), ("--seed", args.seed),
                                          ("--scenario", args.scenarios or None), ("--cycles", args.measured_cycles),
                                          ("--objective", args.objectives or None), ("--optimum", args.optimum),
                                          ("--instance", args.instance), ("--constraints", args.constraints or None),
                                          ("--out", args.out)) if value is not None]
        run_dir, config, study, extend = resumed_run(args, given)
        _check_objectives(run_dir, config)
        problem = _problem(config, study)
        created = False
    else:
        study = load_study(args.study) if args.study is not None else None
        config = _config(args, study)
        problem = _problem(config, study)
        run_dir, created = claim_run_dir(args.out, f"pareto-{config['optimizer']}", config, study)
        extend = False
    result = minimize_in_run_dir("pareto", run_dir, problem, config, resume=bool(args.resume), extend=extend,
                                 created=created, progress=not args.quiet)
    # the run's time over all its sessions (the store keeps the earlier sessions'), as optimize's summary
    return write_pareto_outputs(run_dir, problem, result, config, result.wall_time_s, figures=args.figures)


def _problem(config: dict, study=None) -> HexapodMOProblem:
    if study is not None:
        return study_problem(study, config.get("measured_cycles"), HexapodMOProblem, objectives=config["objectives"])
    if config.get("instance") is not None:
        return HexapodMOProblem.from_instance(config["instance"],
                                              EvaluationSettings(measured_cycles=config.get("measured_cycles")),
                                              objectives=config["objectives"])
    return HexapodMOProblem(scenario_set(config["scenarios"]),
                            EvaluationSettings(measured_cycles=config.get("measured_cycles")),
                            objectives=config["objectives"])


def _valid_objectives(objectives: list) -> bool:
    """Two or more distinct names of :data:`MO_OBJECTIVES`."""
    return (len(objectives) >= 2 and all(isinstance(o, str) and o in MO_OBJECTIVES for o in objectives)
            and len(set(objectives)) == len(objectives))


def _check_objectives(run_dir: Path, config: dict) -> None:
    """A pareto run's config.json names its objectives; an optimize run's does not (a one-line error)."""
    objectives = config.get("objectives")
    if objectives is None:
        raise ValueError(f"{run_dir / 'config.json'} names no 'objectives': {run_dir} is not a pareto run "
                         f"(an optimize run continues with hexapod-gym optimize --resume {run_dir})")
    if not (isinstance(objectives, list) and _valid_objectives(objectives)):
        raise ValueError(f"{run_dir / 'config.json'}: 'objectives' must list two or more distinct names of "
                         f"{', '.join(MO_OBJECTIVES)}, got {objectives!r}")


def reference_designs(optimum=None) -> dict[str, Morphology]:
    """The designs marked on a front: the initial structure, the paper's six Table 7 structures
    (``paper_<column>``) and, given a morphology file (an ``optimize`` summary.json), ``eq12_optimum``."""
    designs = {"initial": Morphology()}
    designs.update({f"paper_{c}": paper_optimum(c) for c in TABLE7_COLUMNS})
    if optimum:
        designs["eq12_optimum"] = load_morphology_file(optimum)
    return designs


def evaluate_designs(problem, designs: dict[str, Morphology], executor="serial",
                     workers: int = 1) -> dict[str, np.ndarray]:
    """Each design's objective vector ``F_o`` under ``problem``, evaluated on a backend (in parallel; as one batch
    where the backend batches)."""
    names = list(designs)
    items = [(i, problem.space.vector({n: designs[k].to_dict()[n] for n in problem.space.names}))
             for i, k in enumerate(names)]
    out = {}
    with make_backend(executor, workers, problem) as backend:
        for outcome in backend.run_batches(items):
            ev = outcome.evaluation
            values = dict(zip(problem.objective_names, ev.values))
            out[names[outcome.index]] = recorded_vector(values, problem.objective_names)
    return {k: out[k] for k in names}


def write_pareto_outputs(run_dir: Path, problem, result, config: dict, wall_time_s: float,
                         figures: bool = True) -> dict:
    """Front, hypervolume, references, summary and figures of a finished multi-objective run."""
    run_dir = Path(run_dir)
    objectives = list(problem.objective_names)
    history = result.history.copy()
    if FEASIBLE_COLUMN not in history:  # a run stored before constraints were recorded
        history[FEASIBLE_COLUMN] = np.nan
    history["flags"] = [flags_text(f) for f in history["flags"]]
    parquet = _has_pyarrow()
    history.to_csv(run_dir / "history.csv")
    if parquet:
        history.to_parquet(run_dir / "history.parquet")

    designs = reference_designs(config.get("optimum"))
    designs["initial"] = problem.morphology(problem.space.x0)  # the initial structure, or a study's start
    reference_values = evaluate_designs(problem, designs, config["executor"], config["workers"])
    scale = reference_values["initial"]  # F_o of the initial structure: every F̂ is relative to it
    F = history[objectives].to_numpy(float)  # NaN where an evaluation failed entirely
    F = np.where(np.isfinite(F), F, np.inf)
    rel = F / scale
    ref_point = np.full(len(objectives), REFERENCE_POINT)

    finite = np.all(np.isfinite(rel), axis=1)
    constrained = bool(config["options"].get("constraints"))
    if constrained:  # the front of the designs that hold every premise (FEASIBLE_COLUMN)
        finite &= history[FEASIBLE_COLUMN].to_numpy(float) == 1.0
    mask = np.zeros(len(rel), bool)
    mask[np.flatnonzero(finite)[non_dominated(rel[finite])]] = True
    front = history.loc[mask, ["generation", *PARAMETER_NAMES, *objectives, "fitness", "flags", FEASIBLE_COLUMN]].copy()
    for o, col in zip(objectives, rel[mask].T):
        front[f"{o}_relative"] = col
    front.to_csv(run_dir / "front.csv")
    if parquet:
        front.to_parquet(run_dir / "front.parquet")

    trace = hypervolume_trace(rel, ref_point)
    pd.DataFrame({"n_evaluations": np.arange(1, len(trace) + 1), "hypervolume": trace}).to_csv(
        run_dir / "hypervolume.csv", index=False)

    front_rel = rel[mask]
    rows = []
    for name, values in reference_values.items():
        r = values / scale
        rows.append({"design": name, **dict(zip(objectives, values.tolist())),
                     **{f"{o}_relative": v for o, v in zip(objectives, r.tolist())},
                     "dominated_by_front": bool(any(dominates(f, r) for f in front_rel)),
                     "dominates_front_points": int(sum(dominates(r, f) for f in front_rel))})
    references = pd.DataFrame(rows)
    references.to_csv(run_dir / "references.csv", index=False)

    idx = np.flatnonzero(mask)
    picks = {f"least_{objectives[0]}": int(idx[np.argmin(front_rel[:, 0])]),
             f"least_{objectives[1]}": int(idx[np.argmin(front_rel[:, 1])]),
             "knee": int(idx[knee_point(front_rel)])}
    picked = {}
    for pick, row in picks.items():
        picked[pick] = {"eval": int(history.index[row]),
                        "objectives": dict(zip(objectives, F[row].tolist())),
                        "objectives_relative": dict(zip(objectives, rel[row].tolist())),
                        "fitness": float(history["fitness"].iloc[row]),
                        "parameters": {n: float(history[n].iloc[row]) for n in PARAMETER_NAMES}}
    summary = {
        "run_dir": str(run_dir), "optimizer": config["optimizer"], "options": config["options"],
        "budget": config["budget"], "n_evaluations": int(len(history)), "seed": config["seed"],
        "workers": config["workers"], "executor": config["executor"], "scenarios": config["scenarios"],
        "objectives": objectives, "initial_objectives": dict(zip(objectives, scale.tolist())),
        "normalisation": "F_o / F_o(initial structure)", "reference_point": ref_point.tolist(),
        "front_size": int(mask.sum()), "hypervolume": float(hypervolume(front_rel, ref_point)),
        "n_feasible": int((history[FEASIBLE_COLUMN] == 1.0).sum()), "front_of": "feasible evaluations" if constrained
        else "all evaluations",
        "picked": picked, "knee_definition": "front point nearest the ideal point after min-max scaling over the front",
        "references": references.to_dict(orient="records"),
        "wall_time_s": wall_time_s, "versions": versions(),
        "finished": _dt.datetime.now().isoformat(timespec="seconds"),
        **({"study": config["study"]} if "study" in config else {}),
    }
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=json_default))
    if figures:
        _plot_hypervolume(trace, run_dir / "hypervolume.png", config)
        _plot_front(rel, mask, objectives, references, {k: rel[v] for k, v in picks.items()}, run_dir / "front.png")
        plt = pyplot()
        for pick in picks:
            m = Morphology.from_mapping(picked[pick]["parameters"])
            plt.imsave(run_dir / f"design_{pick}.png", snapshot(m, width=480, height=360))
    return summary


def _has_pyarrow() -> bool:
    try:
        import pyarrow  # noqa: F401
    except ImportError:
        return False
    return True


def _plot_hypervolume(trace, path, config) -> None:
    plt = pyplot()
    fig, ax = plt.subplots(figsize=(7, 4), dpi=120)
    ax.plot(np.arange(1, len(trace) + 1), trace, color="tab:blue", lw=2)
    ax.set_xlabel("evaluations")
    ax.set_ylabel(f"hypervolume [-] (objectives / initial, reference {REFERENCE_POINT:g})")
    ax.set_title(f"Hypervolume of the front, {config['optimizer']} (seed {config['seed']})")
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


_MARKERS = {"initial": ("s", "black"), "eq12_optimum": ("*", "tab:red")}
_PICK_COLORS = ("tab:green", "tab:purple", "tab:orange")


def _plot_front(rel, mask, objectives, references, picks, path) -> None:
    plt = pyplot()
    pairs = [(i, j) for i in range(len(objectives)) for j in range(i + 1, len(objectives))]
    fig, axes = plt.subplots(1, len(pairs), figsize=(5.2 * len(pairs), 4.8), dpi=110, squeeze=False)
    shown = np.all(rel <= 2.0, axis=1)  # the cloud near the initial structure (falls score ≥ 2.5×)
    for ax, (i, j) in zip(axes[0], pairs):
        ax.scatter(rel[shown & ~mask, i], rel[shown & ~mask, j], s=5, color="tab:gray", alpha=0.3,
                   label="evaluations (≤ 2× initial)")
        ax.scatter(rel[mask, i], rel[mask, j], s=14, color="tab:blue", label="non-dominated set")
        for _, row in references.iterrows():
            name = row["design"]
            marker, color = _MARKERS.get(name, ("D", "tab:brown"))
            ax.scatter(row[f"{objectives[i]}_relative"], row[f"{objectives[j]}_relative"], marker=marker, s=60,
                       color=color, edgecolor="white", zorder=4,
                       label={"initial": "initial structure", "eq12_optimum": "Eq. 12 optimum"}.get(
                           name, "paper Table 7" if name == "paper_all_80x30" else None))
        for (pick, point), color in zip(picks.items(), _PICK_COLORS):
            ax.scatter(point[i], point[j], marker="o", s=90, facecolor="none", edgecolor=color, lw=2,
                       zorder=5, label=pick.replace("_", " "))
        ax.set_xlabel(f"{objectives[i]} / initial [-]")
        ax.set_ylabel(f"{objectives[j]} / initial [-]")
        ax.grid(alpha=0.3)
    axes[0][0].legend(fontsize=7, loc="best")
    fig.suptitle("Pareto front of the design trade-off (objectives relative to the initial structure)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)
