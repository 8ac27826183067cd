"""The main job, ``hexapod-gym optimize``: one optimisation run and its run directory.

A run directory holds::

    config.json              what was asked (optimiser, options, budget, seed, scenarios, the study file's
                             path, sha256 and values that differ from the paper's) — read by --resume
    study.yaml               a copy of the study file (--study), read by --resume
    store.sqlite             every evaluation as it completed, and the optimiser's checkpoints
    history.csv, history.parquet
    summary.json             best parameters by name with units, objectives before/after, budget, seed,
                             versions, wall time
    convergence.png          fitness per evaluation and best so far
    objectives.png           objectives before/after per scenario and the change in % (paper Fig. 8)
    parameters.png           the parameters against their limits and the paper's Table 7
    robot.png                the robot before and after, rendered (paper Fig. 7)
"""

from __future__ import annotations

import datetime as _dt
import json
import sys
import warnings
from pathlib import Path

from optimizers import minimize, registry
from optimizers.executors import SchedulerLostError, check_executor
from optimizers.minimize import build_optimizer
from optimizers.multiobjective import is_multi_objective
from optimizers.two_step import phase_of

from .. import plots
from ..evaluate import evaluate
from ..fitness import EvaluationSettings
from ..instances import instance
from ..morphology import PARAMETERS, Morphology
from ..objectives import flags_text
from ..render import snapshot
from ..scenarios import scenario_set
from ..study import load_study
from .config import (
    DEFAULT_BUDGET,
    DEFAULT_EXECUTOR,
    DEFAULT_POPULATION,
    PAPER_GENERATIONS,
    PAPER_POPULATION,
    RunConfig,
)
from .problem import HexapodProblem
from .rundir import (
    RESUME_MAY_CHANGE,
    STORE_NAME,
    config_writer,
    default_run_dir,
    json_default,
    read_config,
    remove_failed_start,
    resume_config,
    versions,
    write_config,
)
from .study import keep_study, run_study, study_problem

__all__ = ["RunConfig", "run_optimization", "write_run_outputs", "resolve_config", "read_config", "RESUME_MAY_CHANGE",
           "DEFAULT_BUDGET", "DEFAULT_EXECUTOR", "DEFAULT_POPULATION", "PAPER_POPULATION", "PAPER_GENERATIONS"]

def resolve_config(args: RunConfig, study=None) -> dict:
    """The run's config.json from the options asked (``None``: the default), every option checked: an unknown
    optimiser or executor, an option the optimiser does not take, a bad scenario or study file fail here, before
    a run directory is made.  ``study``: ``args.study`` already loaded (``load_study``)."""
    if not isinstance(args, RunConfig):
        raise ValueError(f"resolve_config takes a RunConfig, got {type(args).__name__} {args!r:.80}")
    if args.study is not None and args.scenarios:
        raise ValueError("--scenario cannot be given with --study: the study file's scenarios section is the set")
    if args.study is not None and args.fidelity is not None:
        raise ValueError("--fidelity cannot be given with --study: the study file's settings are the evaluation's")
    if args.instance is not None:
        if args.scenarios or args.study is not None:
            raise ValueError("--instance cannot be given with --scenario or --study: the instance fixes its parameters "
                             "and scenario set")
        instance(args.instance)  # an unknown id fails here, naming the valid ones
    if args.study is not None and study is None:
        study = load_study(args.study)
    optimizer = args.optimizer if args.optimizer is not None else "two-step"
    executor = args.executor if args.executor is not None else DEFAULT_EXECUTOR
    seed = args.seed if args.seed is not None else 0
    two_step = optimizer == "two-step"
    factory = registry.factory(optimizer)  # unknown names fail here, before a run directory is made
    if args.inner is not None and not two_step:
        raise ValueError(f"--inner is two-step's inner optimiser; it does not apply to --optimizer {optimizer}")
    inner = args.inner if args.inner is not None else "pso"
    takes_population = getattr(registry.factory(inner) if two_step else factory, "options", {})
    if args.population is not None and "popsize" not in takes_population:
        raise ValueError(f"--population does not apply to {inner if two_step else optimizer} (it has no "
                         f"population option)")
    population = args.population if args.population is not None else (
        PAPER_POPULATION if args.paper else DEFAULT_POPULATION)
    if args.budget is not None:
        budget = args.budget
    elif args.paper:
        # two-step: pilot, step 1 and step 2 each a full 80 × 30 PSO (the paper reused earlier runs as its
        # pilot); any other optimiser: one 80 × 30 run
        budget = (3 if two_step else 1) * PAPER_POPULATION * PAPER_GENERATIONS
    else:
        budget = DEFAULT_BUDGET
    workers = args.workers if args.workers is not None else (1 if executor == "serial" else 2)
    check_executor(executor, workers)  # a bad executor fails here too, not after the store is made
    scenarios = list(args.scenarios)
    scenario_set(scenarios)
    options = {}
    if two_step:
        options = {"inner": inner, "inner_options": {"popsize": population} if "popsize" in takes_population else {}}
    elif "popsize" in takes_population and (args.population is not None or optimizer != "cmaes"):
        options = {"popsize": population}  # cmaes keeps its own default λ unless --population is given
    if args.measured_cycles is not None and args.measured_cycles < 1:
        raise ValueError(f"--cycles must be a positive integer, got {args.measured_cycles}")
    config = dict(optimizer=optimizer, options=options, budget=int(budget), seed=int(seed),
                  workers=int(workers), executor=executor, scenarios=scenarios,
                  measured_cycles=args.measured_cycles, paper=bool(args.paper))
    if args.fidelity is not None:
        config["fidelity"] = args.fidelity
    if study is not None:
        config["study"] = {**study.record(), "source": str(args.study)}  # the path as given
    if args.instance is not None:
        config["instance"] = args.instance
    return config


def _say(args: RunConfig, text: str) -> None:
    """Progress of the command, on stderr (stdout keeps the results)."""
    if not args.quiet:
        print(text, file=sys.stderr, flush=True)


def _problem(config: dict, study=None) -> HexapodProblem:
    if study is not None:
        return study_problem(study, config.get("measured_cycles"))
    if config.get("instance") is not None:
        return HexapodProblem.from_instance(config["instance"],
                                            EvaluationSettings(measured_cycles=config.get("measured_cycles")),
                                            fidelity=config.get("fidelity"))
    return HexapodProblem(scenario_set(config["scenarios"]) if config["scenarios"] else None,
                          EvaluationSettings(measured_cycles=config.get("measured_cycles")),
                          fidelity=config.get("fidelity"))


def run_optimization(args: RunConfig) -> dict:
    """Run (or resume) the optimisation that ``args`` describes; write the run directory; return the summary.

    Everything is checked before the run directory is made; a start that fails before its first evaluation
    leaves nothing behind.
    """
    if not isinstance(args, RunConfig):
        raise ValueError(f"run_optimization takes a RunConfig, got {type(args).__name__} {args!r:.80}")
    extend = False
    if args.resume:
        given = [flag for flag, value in (("--optimizer", args.optimizer), ("--inner", args.inner),
                                          ("--population", args.population),
                                          ("--seed", args.seed), ("--scenario", args.scenarios or None),
                                          ("--cycles", args.measured_cycles), ("--out", args.out),
                                          ("--fidelity", args.fidelity),
                                          ("--paper", args.paper or None), ("--instance", args.instance))
                 if value is not None]
        run_dir, config, study, extend = resumed_run(args, given)
        problem = _problem(config, study)
        created = False
    else:
        study = load_study(args.study) if args.study is not None else None
        config = resolve_config(args, study)
        _refuse_multi_objective(config)
        problem = _problem(config, study)
        _check_optimizer_options(config, problem)
        run_dir, created = claim_run_dir(args.out, config["optimizer"], config, study)
    result = minimize_in_run_dir("optimize", run_dir, problem, config, resume=bool(args.resume), extend=extend,
                                 created=created, progress=not args.quiet)
    summary = write_run_outputs(run_dir, problem, result, config, result.wall_time_s,
                                figures=args.figures, say=lambda t: _say(args, t))
    return summary


def resumed_run(args: RunConfig, given: list[str]) -> tuple[Path, dict, object, bool]:
    """``--resume RUN``: its directory, its config (with ``args``' executor and workers, and a larger ``--budget``
    where its optimiser can extend), its study and whether the budget was extended; ``given``: the other flags
    given with it (each refused)."""
    run_dir = Path(args.resume)
    config = resume_config(run_dir, given, args.executor, args.workers)
    study = run_study(run_dir, config, args.study)
    extend = args.budget is not None and args.budget != config["budget"]
    if extend:
        config = extended_config(run_dir, config, args.budget)
    return run_dir, config, study, extend


def claim_run_dir(out, label: str, config: dict, study=None) -> tuple[Path, bool]:
    """A new run's directory (``out``, or ``runs/<time>-<label>-seed<seed>``): refused if it holds a run already;
    ``config.json`` is written first, which claims it (a second start with it writes nothing), then the study
    file's copy; where it is goes to stderr before the work starts, since it is what ``--resume`` needs if the run
    is interrupted.  Returns the directory and whether it was created."""
    run_dir = Path(out) if out else default_run_dir(label, config["seed"])
    if (run_dir / STORE_NAME).exists():
        raise ValueError(f"{str(run_dir)!r} already holds a run; use --resume {run_dir} to continue it")
    created = not run_dir.exists()
    run_dir.mkdir(parents=True, exist_ok=True)
    write_config(run_dir, config, new=True)
    if study is not None:
        keep_study(run_dir, study)
    print(f"run directory: {run_dir}  (continue an interrupted run with --resume {run_dir})", file=sys.stderr,
          flush=True)
    return run_dir, created


def minimize_in_run_dir(command: str, run_dir: Path, problem, config: dict, *, resume: bool, extend: bool,
                        created: bool, progress: bool):
    """``minimize`` on ``config`` with the run directory's store; returns its result.

    A start that fails before its first evaluation leaves nothing behind; a resume's new executor and workers go
    into config.json only once the store has been opened for writing; a lost Dask scheduler's error says how to
    continue (``hexapod-gym <command> --resume``)."""
    store_existed = (run_dir / STORE_NAME).exists()
    record_config = config_writer(run_dir, config) if resume else None
    try:
        result = minimize(problem, config["budget"], optimizer=config["optimizer"], options=config["options"],
                          executor=config["executor"], n_workers=config["workers"], seed=config["seed"],
                          store=run_dir / STORE_NAME, resume=resume, extend=extend, callback=record_config,
                          progress=progress)
    except FileExistsError as exc:  # the store's own wording is the API's (resume=True)
        raise ValueError(f"{run_dir} already holds a run store; continue it with --resume {run_dir}") from exc
    except Exception as exc:
        if not resume:
            remove_failed_start(run_dir, created, store_existed)
        if isinstance(exc, SchedulerLostError) and (run_dir / STORE_NAME).exists():
            raise SchedulerLostError(f"{exc}: hexapod-gym {command} --resume {run_dir} --executor processes") from None
        raise
    if record_config is not None:
        record_config(None)  # a resume of a complete run: no generation ran, the store was checked
    return result



def _refuse_multi_objective(config: dict) -> None:
    """``optimize`` minimises one fitness (Eq. 13): a multi-objective optimiser, or one as two-step's inner
    optimiser, is refused before anything is simulated or written (``hexapod-gym pareto`` runs those)."""
    if is_multi_objective(registry.factory(config["optimizer"])):
        raise ValueError(f"--optimizer {config['optimizer']} is a multi-objective optimiser and optimize minimises "
                         f"one fitness; run it with hexapod-gym pareto --optimizer {config['optimizer']}")
    inner = config["options"].get("inner") if config["optimizer"] == "two-step" else None
    if inner is not None and is_multi_objective(registry.factory(inner)):
        raise ValueError(f"--inner {inner} is a multi-objective optimiser; two-step's inner optimiser minimises "
                         f"one fitness (pso, cmaes, ga, random, ng:<name>; hexapod-gym pareto runs {inner})")


def extended_config(run_dir: Path, config: dict, budget: int):
    """``--resume RUN --budget N``: the run's config with the larger budget, once the optimiser allows it (its
    ``budget_dependence`` is empty); :func:`~hexapod_gym.app.rundir.config_writer` writes it into config.json
    after the store has been opened and the first generation replayed (a refused extension changes nothing)."""
    if budget <= config["budget"]:
        raise ValueError(f"--budget {budget} with --resume extends a run to a larger budget; {run_dir} has a budget "
                         f"of {config['budget']} already")
    factory = registry.factory(config["optimizer"])
    reason = getattr(getattr(factory, "cls", factory), "budget_dependence", "it does not say whether it can")
    if reason:
        raise ValueError(f"--budget cannot extend {run_dir}: optimizer {config['optimizer']!r} cannot continue a run "
                         f"to a larger budget: {reason}")
    return {**config, "budget": int(budget)}


def _check_optimizer_options(config: dict, problem) -> None:
    """Build the optimiser as ``minimize`` will, so that a bad option fails before the run directory is made (its
    warnings, e.g. two-step's short phases, are left to ``minimize``'s build, which shows them once)."""
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        build_optimizer(problem, config["optimizer"], config["options"], seed=config["seed"], budget=config["budget"])


def write_run_outputs(run_dir: Path, problem, result, config: dict, wall_time_s: float, figures: bool = True,
                      say=lambda text: None) -> dict:
    """History files, ``summary.json`` and the figures of a finished run.

    ``wall_time_s``: the run's time over all its sessions (``Result.wall_time_s``).  ``say``: progress lines.
    """
    run_dir = Path(run_dir)
    history = result.history.copy()
    history["flags"] = [flags_text(f) for f in history["flags"]]
    if "phase_evaluations" in result.extra:
        history.insert(1, "phase", [phase_of(int(i), result.extra) for i in history.index])
    history.to_csv(run_dir / "history.csv")
    try:
        history.to_parquet(run_dir / "history.parquet")
    except ImportError:  # pyarrow is an optional extra; the CSV holds the same table
        say("history.parquet not written (it needs pyarrow: pip install 'hexapod-gym[parquet]'); "
            "history.csv has it all")

    best = Morphology.from_mapping(result.best_parameters)
    say(f"evaluating the initial and the best structure on {len(problem.scenarios)} scenario(s) …")
    start = problem.morphology(problem.space.x0)  # the initial structure, or a study's starting design
    before = evaluate(start, problem.scenarios, problem.settings)
    after = evaluate(best, problem.scenarios, problem.settings)
    units = {p.name: p.unit for p in PARAMETERS}
    summary = {
        "run_dir": str(run_dir),
        "optimizer": config["optimizer"],
        "options": config["options"],
        "budget": config["budget"],
        "n_evaluations": int(len(history)),
        "seed": config["seed"],
        "workers": config["workers"],
        "executor": config["executor"],
        "best_fitness": float(result.best_fitness),
        "initial_fitness": float(before.multi_fitness),
        "best_parameters": {k: {"value": v, "unit": units[k]} for k, v in best.to_dict().items()},
        "objectives_before": before.to_frame().drop(columns=["flags"]).to_dict(orient="records"),
        "objectives_after": after.to_frame().drop(columns=["flags"]).to_dict(orient="records"),
        "flags_after": after.flags,
        **({"fidelity": problem.fidelity.describe()} if getattr(problem, "fidelity", None) is not None else {}),
        **({"physics_steps": int(history["physics_steps"].sum())
                              + int(result.extra.get("screening", {}).get("physics_steps", 0))}
           if "physics_steps" in history else {}),
        **({"study": config["study"]} if "study" in config else {}),
        "wall_time_s": wall_time_s,
        "versions": versions(),
        "finished": _dt.datetime.now().isoformat(timespec="seconds"),
    }
    if result.extra:
        summary["optimizer_report"] = result.extra
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=json_default))
    if figures:
        say("writing figures and renders (convergence, objectives, parameters, robot) …")
        plots.plot_convergence(history, run_dir / "convergence.png", initial_fitness=before.multi_fitness,
                               title=f"Convergence of {config['optimizer']} (seed {config['seed']})")
        plots.plot_objectives_before_after(before.to_frame(), after.to_frame(), run_dir / "objectives.png")
        plots.plot_parameters(best.to_dict(), run_dir / "parameters.png")
        plots.plot_before_after_images(snapshot(start), snapshot(best), run_dir / "robot.png")
    return summary
