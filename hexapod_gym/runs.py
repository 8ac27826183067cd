"""The main job, ``hexapod-gym optimize``: one optimisation run and its run directory.

A run directory holds::

    config.json              what was asked (optimiser, options, budget, seed, scenarios) — read by --resume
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
import platform
import sys
from pathlib import Path

from .evaluate import scenario_set
from .morphology import PARAMETERS, Morphology

__all__ = ["run_optimization", "DEFAULT_BUDGET", "PAPER_POPULATION", "PAPER_GENERATIONS"]

#: Default budget of ``optimize``: about 10 minutes on a 2-core machine (2 workers, ≈ 0.4 s per
#: evaluation each including overheads; measured, see the README's performance table).
DEFAULT_BUDGET = 1200
#: Default population of the inner PSO (and of population-based plugins).
DEFAULT_POPULATION = 40
#: The paper's PSO settings for ``--paper`` (§5.4: 80 × 30 per step).
PAPER_POPULATION, PAPER_GENERATIONS = 80, 30


def _config_from_args(args) -> dict:
    from optimizers import registry
    from optimizers.executors import check_executor

    optimizer = args.optimizer if args.optimizer is not None else "two-step"
    executor = args.executor if args.executor is not None else "processes"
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
    if budget < 1:
        raise ValueError(f"--budget must be a positive number of evaluations, got {budget}")
    if population < 2:
        raise ValueError(f"--population must be at least 2, got {population}")
    workers = args.workers if args.workers is not None else (1 if executor == "serial" else 2)
    if workers < 1:
        raise ValueError(f"--workers must be at least 1, got {workers}")
    check_executor(executor, workers)  # a bad executor fails here too, not after the store is made
    scenarios = list(args.scenario or [])
    scenario_set(scenarios)
    options = {}
    if two_step:
        options = {"inner": inner, "inner_options": {"popsize": population} if "popsize" in takes_population else {}}
    elif "popsize" in takes_population and (args.population is not None or optimizer != "cmaes"):
        options = {"popsize": population}  # cmaes keeps its own default λ unless --population is given
    if args.cycles is not None and args.cycles < 1:
        raise ValueError(f"--cycles must be a positive integer, got {args.cycles}")
    return dict(optimizer=optimizer, options=options, budget=int(budget), seed=int(seed),
                workers=int(workers), executor=executor, scenarios=scenarios,
                measured_cycles=args.cycles, paper=bool(args.paper))


def _versions() -> dict:
    import importlib.metadata as md

    out = {"python": platform.python_version()}
    for dist in ("hexapod-gym", "mujoco", "gymnasium", "numpy", "cma", "nevergrad", "pymoo", "dask", "pandas"):
        try:
            out[dist] = md.version(dist)
        except md.PackageNotFoundError:
            pass
    return out


#: config.json's keys and their types (``--resume`` reads them back).
_CONFIG_KEYS = {"optimizer": str, "options": dict, "budget": int, "seed": int, "workers": int, "executor": str,
                "scenarios": list}
#: What may change on ``--resume``: where the evaluations run, which does not change any result (the same seed
#: gives the same history on every executor); e.g. a run whose Dask scheduler is gone, continued on processes.
RESUME_MAY_CHANGE = ("--executor", "--workers")


def _say(args, text: str) -> None:
    """Progress of the command, on stderr (stdout keeps the results)."""
    if not getattr(args, "quiet", False):
        print(text, file=sys.stderr, flush=True)


def read_config(run_dir: Path) -> dict:
    """A run directory's ``config.json``, checked: a one-line ``ValueError`` naming the file and the key."""
    cfg_path = Path(run_dir) / "config.json"
    if not cfg_path.exists():
        raise FileNotFoundError(f"{str(run_dir)!r} is not a run directory (no config.json)")
    try:
        config = json.loads(cfg_path.read_text(encoding="utf-8"))
    except (ValueError, UnicodeDecodeError) as exc:
        raise ValueError(f"{cfg_path}: not valid JSON ({str(exc).splitlines()[0]})") from None
    if not isinstance(config, dict):
        raise ValueError(f"{cfg_path}: must hold a JSON object of the run's settings")
    for key, kind in _CONFIG_KEYS.items():
        if key not in config:
            raise ValueError(f"{cfg_path}: missing key {key!r} (a run's config.json has {', '.join(_CONFIG_KEYS)})")
        value = config[key]
        if isinstance(value, bool) or not isinstance(value, kind):
            raise ValueError(f"{cfg_path}: {key!r} must be a JSON {kind.__name__}, got {value!r}")
    cycles = config.get("measured_cycles")
    if cycles is not None and (isinstance(cycles, bool) or not isinstance(cycles, int)):
        raise ValueError(f"{cfg_path}: 'measured_cycles' must be an integer or null, got {cycles!r}")
    if not all(isinstance(s, str) for s in config["scenarios"]):
        raise ValueError(f"{cfg_path}: 'scenarios' must be a list of scenario words, got {config['scenarios']!r}")
    return config


def _stored_evaluations(store: Path) -> int:
    """Evaluations in a run store (0 if it does not exist or holds no table yet); read-only."""
    import sqlite3

    if not store.exists():
        return 0
    try:
        with sqlite3.connect(f"file:{store}?mode=ro", uri=True) as db:
            return int(db.execute("SELECT COUNT(*) FROM evaluations").fetchone()[0])
    except sqlite3.Error:
        return -1  # unreadable: keep it, it is not ours to judge here


def _remove_failed_start(run_dir: Path, created: bool) -> None:
    """After a start that failed before any evaluation: remove what this start wrote, so that no directory
    without results (or a config.json of a run that never ran) is left behind."""
    store = run_dir / "store.sqlite"
    if _stored_evaluations(store) != 0:
        return
    for f in (store, Path(f"{store}-wal"), Path(f"{store}-shm"), Path(f"{store}-journal"), run_dir / "config.json"):
        f.unlink(missing_ok=True)
    if created:
        try:
            run_dir.rmdir()
        except OSError:  # not empty: something else is in it
            pass


def _problem(config: dict):
    from optimizers.hexapod import HexapodProblem

    from .fitness import Settings

    return HexapodProblem(scenario_set(config["scenarios"]), Settings(measured_cycles=config.get("measured_cycles")))


def run_optimization(args) -> dict:
    """Run (or resume) the optimisation that ``args`` describes; write the run directory; return the summary.

    Everything is checked before the run directory is made; a start that fails before its first evaluation
    leaves nothing behind.
    """
    from optimizers import minimize

    if args.resume:
        given = [flag for flag, value in (("--optimizer", args.optimizer), ("--inner", args.inner),
                                          ("--budget", args.budget), ("--population", args.population),
                                          ("--seed", args.seed), ("--scenario", args.scenario or None),
                                          ("--cycles", args.cycles), ("--out", args.out),
                                          ("--paper", args.paper or None)) if value is not None]
        if given:
            raise ValueError(f"--resume continues the run exactly as configured in its config.json; "
                             f"{', '.join(given)} cannot be given with it (only {' and '.join(RESUME_MAY_CHANGE)} "
                             f"may, as they do not change results)")
        run_dir = Path(args.resume)
        config = read_config(run_dir)
        if not (run_dir / "store.sqlite").exists():
            raise FileNotFoundError(f"{run_dir / 'store.sqlite'} is missing: --resume continues a run from its store "
                                    f"(copy the store back, or start a new run with --out)")
        changed = {}
        if args.executor is not None:
            changed["executor"] = args.executor
        if args.workers is not None:
            changed["workers"] = args.workers
        if changed:
            from optimizers.executors import check_executor

            executor = changed.get("executor", config["executor"])
            workers = changed.get("workers", 1 if executor == "serial" else config["workers"])
            if workers < 1:
                raise ValueError(f"--workers must be at least 1, got {workers}")
            check_executor(executor, workers)
            config.update(executor=executor, workers=int(workers))
        problem = _problem(config)
        if changed:
            (run_dir / "config.json").write_text(json.dumps(config, indent=2))
        created = False
    else:
        config = _config_from_args(args)
        problem = _problem(config)
        _check_optimizer_options(config, problem)
        stamp = _dt.datetime.now().strftime("%Y%m%d-%H%M%S")
        run_dir = Path(args.out) if args.out else Path("runs") / f"{stamp}-{config['optimizer']}-seed{config['seed']}"
        if (run_dir / "store.sqlite").exists():
            raise ValueError(f"{str(run_dir)!r} already holds a run; use --resume {run_dir} to continue it")
        created = not run_dir.exists()
        run_dir.mkdir(parents=True, exist_ok=True)
        (run_dir / "config.json").write_text(json.dumps(config, indent=2))
        # first, before the work: the directory is what --resume needs if the run is interrupted
        print(f"run directory: {run_dir}  (continue an interrupted run with --resume {run_dir})", file=sys.stderr,
              flush=True)
    try:
        result = minimize(problem, config["budget"], optimizer=config["optimizer"], options=config["options"],
                          executor=config["executor"], n_workers=config["workers"], seed=config["seed"],
                          store=run_dir / "store.sqlite", resume=bool(args.resume), progress=not args.quiet)
    except FileExistsError as exc:  # the store's own wording is the API's (resume=True)
        raise ValueError(f"{run_dir} already holds a run store; continue it with --resume {run_dir}") from exc
    except Exception:
        if not args.resume:
            _remove_failed_start(run_dir, created)
        raise
    summary = write_run_outputs(run_dir, problem, result, config, result.wall_time_s,
                                figures=not getattr(args, "no_figures", False), say=lambda t: _say(args, t))
    return summary


def _check_optimizer_options(config: dict, problem) -> None:
    """Build the optimiser once, as ``minimize`` will, so that a bad option fails before the run directory."""
    from optimizers import registry

    registry.factory(config["optimizer"])(problem.space, config["seed"], budget=config["budget"], **config["options"])


def write_run_outputs(run_dir: Path, problem, result, config: dict, wall_time_s: float, figures: bool = True,
                      say=lambda text: None) -> dict:
    """History files, ``summary.json`` and the figures of a finished run.

    ``wall_time_s``: the run's time over all its sessions (``Result.wall_time_s``).  ``say``: progress lines.
    """
    from . import plots
    from .evaluate import evaluate

    run_dir = Path(run_dir)
    history = result.history.copy()
    history["flags"] = [";".join(f) for f in history["flags"]]
    if "phase_evaluations" in result.extra:
        from optimizers.two_step import phase_of

        history.insert(1, "phase", [phase_of(int(i), result.extra) for i in history.index])
    history.to_csv(run_dir / "history.csv")
    try:
        history.to_parquet(run_dir / "history.parquet")
    except ImportError:  # pyarrow is an optional extra; the CSV holds the same table
        say("history.parquet not written (it needs pyarrow: pip install 'hexapod-gym[parquet]'); history.csv has it all")

    best = Morphology.from_mapping(result.best_parameters)
    say(f"evaluating the initial and the best structure on {len(problem.scenarios)} scenario(s) …")
    before = evaluate(Morphology(), problem.scenarios, problem.settings)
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
        "wall_time_s": wall_time_s,
        "versions": _versions(),
        "finished": _dt.datetime.now().isoformat(timespec="seconds"),
    }
    if result.extra:
        summary["optimizer_report"] = result.extra
    (run_dir / "summary.json").write_text(json.dumps(summary, indent=2, default=_json_default))
    if figures:
        say("writing figures and renders (convergence, objectives, parameters, robot) …")
        plots.plot_convergence(history, run_dir / "convergence.png", initial_fitness=before.multi_fitness,
                               title=f"Convergence of {config['optimizer']} (seed {config['seed']})")
        plots.plot_objectives_before_after(before.to_frame(), after.to_frame(), run_dir / "objectives.png")
        plots.plot_parameters(best.to_dict(), run_dir / "parameters.png")
        from .render import snapshot

        plots.plot_before_after_images(snapshot(Morphology()), snapshot(best), run_dir / "robot.png")
    return summary


def _json_default(o):
    import numpy as np

    if isinstance(o, (np.floating, np.integer)):
        return o.item()
    if isinstance(o, np.ndarray):
        return o.tolist()
    if hasattr(o, "to_dict"):
        return o.to_dict()
    return str(o)
