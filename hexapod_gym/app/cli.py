"""The ``hexapod-gym`` command: optimise, evaluate, validate, render, export, list scenarios, the Pareto front.

Errors a user can make (unknown parameter, bad value, missing or malformed file, unknown scenario or
optimiser) end with a one-line message on stderr and exit status 2, without a traceback: the package refuses bad
input with a ``ValueError`` (or :class:`UserError`) of its own, files and servers fail with an ``OSError``.  Anything
else is a bug and keeps its traceback: other exceptions, and a ``ValueError`` raised inside a library rather than
by this package.  Warnings (e.g. a budget too short for two-step's phases) are one line each on stderr, each text
once.
"""

from __future__ import annotations

import argparse
import json
import os
import sqlite3
import sys
import traceback
import warnings
from pathlib import Path

from optimizers.base import MAX_SEED
from optimizers.store import RunStore

from .._validate import INTEGER_LITERAL, parse_real
from ..fidelity import FIDELITIES
from ..morphology import PAPER_FINAL_COLUMN
from .config import DEFAULT_BUDGET, DEFAULT_EXECUTOR, DEFAULT_POPULATION, MAX_POPULATION

__all__ = ["main", "build_parser", "UserError"]

EXIT_USER_ERROR = 2
#: The packages whose own ``ValueError``s are refusals of bad input (the CLI prints them in one line).
_OWN_PACKAGES = tuple(str(Path(__import__(name).__file__).parent) + os.sep for name in ("hexapod_gym", "optimizers"))


class UserError(Exception):
    """A mistake of the command's user (printed in one line, exit status 2)."""


def _is_user_error(exc: BaseException) -> bool:
    """A refusal of bad input: a :class:`UserError`, an ``OSError`` or a corrupt store, or a ``ValueError`` raised by
    this package's own code (the innermost frame of its traceback is ours; a library's ``ValueError`` is a bug)."""
    if isinstance(exc, (UserError, OSError, sqlite3.DatabaseError)):
        return True
    if not isinstance(exc, ValueError):
        return False
    frames = traceback.extract_tb(exc.__traceback__)
    return bool(frames) and frames[-1].filename.startswith(_OWN_PACKAGES)


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    """``warnings.showwarning`` of the command: ``hexapod-gym: warning: <text>`` on stderr, no source line."""
    text = str(message).splitlines()[0] if str(message) else category.__name__
    print(f"hexapod-gym: warning: {text}", file=sys.stderr)


class _Parser(argparse.ArgumentParser):
    """argparse with the project's error format: one line on stderr, exit status 2."""

    def error(self, message):
        self.exit(EXIT_USER_ERROR, f"{self.prog}: error: {message} (see {self.prog} --help)\n")


def _int_in(lo: int, hi: int | None = None):
    """An argparse type: an integer in [lo, hi] (the message names the range; argparse names the flag)."""
    def parse(text: str) -> int:
        # ASCII digits only: int() would also read "١" or "１" (other scripts' digits), "1_0" and blanks
        value = int(text, 10) if INTEGER_LITERAL.fullmatch(text) else None
        if value is None or value < lo or (hi is not None and value > hi):
            raise argparse.ArgumentTypeError(f"must be an integer in [{lo}, {'inf' if hi is None else hi}], "
                                             f"got {text!r}")
        return value

    parse.__name__ = "integer"
    return parse


def _real():
    """An argparse type: an ASCII decimal number (``float`` would also take "١", "1_0", " 1", "nan"); its range is
    the command's to check."""
    def parse(text: str) -> float:
        try:
            return parse_real("value", text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be a decimal number written in ASCII digits (e.g. 0.5, 2, 1e-3), "
                                             f"got {text!r}") from None

    parse.__name__ = "number"
    return parse


def _cycles_type():
    from ..fitness import MAX_MEASURED_CYCLES

    return _int_in(1, MAX_MEASURED_CYCLES)


def _cycles_help() -> str:
    from ..fitness import MAX_MEASURED_CYCLES

    return (f"measured gait cycles per evaluation, 1…{MAX_MEASURED_CYCLES} (default 3; the bound: a simulation "
            f"holds ≈ 1.1 MB per cycle)")




def _add_morphology_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("morphology (default: the paper's initial structure)")
    g.add_argument("--initial", action="store_true", help="the paper's initial structure (Table 2)")
    g.add_argument("--paper-optimum", nargs="?", const=PAPER_FINAL_COLUMN, metavar="COLUMN",
                   help=f"a parameter set of the paper's Table 7 (default column: {PAPER_FINAL_COLUMN})")
    g.add_argument("--file", metavar="PATH",
                   help="a JSON/YAML mapping of parameter names to values, or a run's summary.json")
    g.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override one parameter, SI units (repeatable)")
    p.add_argument("--study", metavar="FILE", help=_STUDY_HELP + "; the morphology defaults to its starting design")


_STUDY_HELP = ("a design study file (YAML; `hexapod-gym study init` writes the paper's): the robot's constants, search "
               "space, scenario set and evaluation settings")


def _study(args):
    """The study file of ``--study``, loaded (``None`` without one)."""
    from ..study import load_study

    return load_study(args.study) if getattr(args, "study", None) else None


def _settings(args, study):
    """The evaluation settings: the study's (or the defaults), with ``--cycles`` if given."""
    from ..fitness import EvaluationSettings
    from .study import study_settings

    cycles = getattr(args, "cycles", None)
    if study is not None:
        return study_settings(study, cycles)
    return EvaluationSettings(measured_cycles=cycles) if cycles is not None else EvaluationSettings()


def _morphology(args, study=None):
    from ..morphology_io import parse_assignments, resolve_morphology, search_box_notes

    m = resolve_morphology(initial=args.initial, paper=args.paper_optimum, file=args.file, assignments=args.set,
                           base=None if study is None else study.start)
    for note in search_box_notes(m, parse_assignments(args.set)):
        print(note, file=sys.stderr)
    return m


def _scenarios(names):
    from ..scenarios import scenario_set

    return scenario_set(names)


# ---------------------------------------------------------------------------------------------- commands
def cmd_scenarios(args) -> int:
    from ..scenarios import CATALOGUE, GENERIC_ID, PAPER_SET

    print(f"{'id':<28} {'name':<16} {'slope [deg]':>11} {'payload [kg]':>12} {'friction':>8}  gait")
    for s in CATALOGUE:
        sc = s.scenario
        print(f"{s.env_id:<28} {s.name:<16} {sc.slope_deg:>11g} {sc.payload_kg:>12g} {sc.friction:>8g}  {sc.gait}")
    print(f"{GENERIC_ID:<28} {'(generic)':<16} {'slope_deg=':>11} {'payload_kg=':>12} {'friction=':>8}  gait=")
    print("paper optimisation set (Eq. 13): " + " + ".join(f"{w.weight:g}·{w.name}" for w in PAPER_SET))
    return 0


def cmd_evaluate(args) -> int:
    import pandas as pd

    from ..evaluate import evaluate
    from ..fitness import scenario_fitness, weighted_fitness

    study = _study(args)
    m = _morphology(args, study)
    settings = _settings(args, study)
    scenarios = _scenarios(args.scenario) if study is None else (
        study.on_ground(_scenarios(args.scenario)) if args.scenario else study.scenarios)
    res = evaluate(m, scenarios, settings)
    df = res.to_frame()
    cols = ["scenario", "weight", "energy", "cost_of_transport", "rotation", "torque", "dexterity", "translation",
            "vibration", "mass", "speed", "fitness", "flags"]
    if args.json:
        print(json.dumps({"morphology": m.to_dict(), "multi_fitness": res.multi_fitness,
                          "scenarios": df.to_dict(orient="records")}, indent=2, default=float))
        return 0
    # the initial structure's value on this very set: each scenario's fitness of the reference against itself
    initial = weighted_fitness(res.scenarios, {ws.name: scenario_fitness(res.references[ws.name],
                                                                          res.references[ws.name], settings)
                                                for ws in res.scenarios})
    floored = [res.objectives[ws.name].displacement <= settings.min_displacement for ws in res.scenarios]
    penalised = [bool(set(res.flags[ws.name]) & {"fall", "diverged", "no_progress"}) for ws in res.scenarios]
    table = df[cols].copy()
    table["energy"] = [f"{e:.5g}" + ("*" if f else "") for e, f in zip(df["energy"], floored)]
    table["fitness"] = [f"{v:.5g}" + ("†" if p else "") for v, p in zip(df["fitness"], penalised)]
    with pd.option_context("display.width", 200, "display.max_columns", 30, "display.float_format", "{:.5g}".format):
        print(table.to_string(index=False))
    start = "initial structure" if study is None else f"the starting design of study {study.name}"
    print(f"multi-scenario fitness: {res.multi_fitness:.6g}  ({start} on this set: {initial:.6g})")
    print("units: energy J/m, rotation deg, torque N·m, translation m, vibration m/s², mass kg, speed m/s")
    if any(floored):
        print(f"*: moved less than {settings.min_displacement * 1000:g} mm; the energy is E over that floor "
              f"(f_E = E / {settings.min_displacement * 1000:g} mm), not a cost per metre walked")
    if any(penalised):
        print(f"†: a penalty, not a sum of terms: the run fell or diverged (scored {settings.fall_penalty:g}·(2 − "
              f"completed fraction of the window)) or made no progress (scored {settings.fall_penalty:g}·(2 − progress/"
              f"{settings.min_progress:g}))")
    return 0


#: What ``validate``'s rows are (printed under the table and in ``--help``).
_VALIDATE_ROWS = ("rows: energy = f_E [J/m]; energy_norm_paper = f_E − 39·slope_deg (the paper's slope normalisation, "
                  "§5.5); energy_norm_fitted = f_E − c·slope_deg with c fitted to the original structure; torque = "
                  "f_τ [N·m]; rotation = f_r [deg].  In a paired test the slope term cancels: the energy_norm rows "
                  "have the energy's t and p.")


def _energy_norm_note(res) -> str:
    """How the energy_norm rows' means and medians relate to the energy's, read from the printed table."""
    import numpy as np

    rows = res.tests.set_index("objective")
    if "energy" not in rows.index or not res.compared.any():
        return ""
    same = lambda col: all(np.isclose(rows.loc[n, col], rows.loc["energy", col], rtol=1e-12, atol=1e-9)  # noqa: E731
                           for n in ("energy_norm_paper", "energy_norm_fitted"))
    means, medians = same("mean_original") and same("mean_candidate"), same("median_original") and same(
        "median_candidate")
    if means and not medians:
        return ("the energy_norm rows' means equal the energy's (the compared slopes average 0°, so the slope term "
                "shifts no mean); their medians differ.")
    if means and medians:
        return ("the energy_norm rows' means and medians equal the energy's (the compared slopes' mean and median "
                "are 0°).")
    return "the energy_norm rows' means and medians are the energy's shifted by the slope term."


#: ``validate --quick``: every 9th scenario of the grid (6 of 54, slopes −40…40°) with one measured cycle — a
#: check that the command and its tests run, not a validation.
QUICK_VALIDATION_EVERY = 9


def cmd_validate(args) -> int:
    import pandas as pd

    from ..scenarios import VALIDATION_GRID
    from ..validation import PAPER_SLOPE_COEFFICIENT, validate

    study = _study(args)
    m = _morphology(args, study)
    if args.quick and args.cycles is not None:
        raise ValueError("--quick sets --cycles 1; give one of them")
    if args.quick:
        args.cycles = 1
    grid = VALIDATION_GRID[::QUICK_VALIDATION_EVERY] if args.quick else VALIDATION_GRID
    if study is not None:  # the grid on the study's own foot-ground friction
        grid = tuple(ws.scenario for ws in study.on_ground(grid))
    res = validate(m, None if study is None else study.start, scenarios=grid, settings=_settings(args, study),
                   n_workers=args.workers, progress=not args.quiet)
    with pd.option_context("display.width", 200, "display.float_format", "{:.4g}".format):
        print(res.tests.to_string(index=False))
    print(_VALIDATE_ROWS)
    note = _energy_norm_note(res)
    if note:
        print(note)
    print(f"slope coefficient of the energy: fitted {res.fitted_slope_coefficient:.3g} J/m/deg "
          f"(paper: {PAPER_SLOPE_COEFFICIENT:g}); scenarios excluded (a structure fell, diverged or made no progress): "
          f"{res.excluded}")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        res.table.to_csv(out / "validation_scenarios.csv", index=False)
        res.tests.to_csv(out / "validation_tests.csv", index=False)
        print(f"written: {out / 'validation_scenarios.csv'}, {out / 'validation_tests.csv'}")
    return 0


def cmd_render(args) -> int:
    from ..render import save_picture, save_video, snapshot, walk_frames

    study = _study(args)
    m = _morphology(args, study)
    ws = _scenarios([args.scenario])[0] if study is None else study.on_ground([args.scenario])[0]
    settings = None if study is None else study.settings
    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix in (".png", ".jpg", ".jpeg"):
        save_picture(out, snapshot(m, ws.scenario, width=args.width, height=args.height, at_s=args.at,
                                   settings=settings))
    elif suffix in (".mp4", ".gif"):
        frames = walk_frames(m, ws.scenario, width=args.width, height=args.height, fps=args.fps,
                             seconds=args.seconds, progress=not args.quiet, settings=settings)
        save_video(out, frames, fps=args.fps)
    else:
        raise ValueError(f"--out must end in .png, .jpg, .mp4 or .gif, got {out.name!r}")
    print(f"written: {out}")
    return 0


def cmd_optimize(args) -> int:
    from .runs import RunConfig, run_optimization

    summary = run_optimization(RunConfig.from_args(args))
    start = "the study's starting design" if "study" in summary else "initial structure"
    print(f"best multi-scenario fitness: {summary['best_fitness']:.6g} ({start}: "
          f"{summary['initial_fitness']:.6g}); run directory: {summary['run_dir']}")
    return 0


# ---------------------------------------------------------------------------------------------- export
def cmd_export(args) -> int:
    from ..constants import DEFAULT_CONSTANTS
    from ..export import export_design

    study = _study(args)
    ws = _scenarios([args.scenario])[0] if study is None else study.on_ground([args.scenario])[0]
    done = export_design(_morphology(args, study), args.out, scenario=ws.scenario, picture=not args.no_picture,
                         width=args.width, height=args.height,
                         constants=DEFAULT_CONSTANTS if study is None else study.constants,
                         settings=None if study is None else study.settings)
    written = [done.mjcf, done.sheet_csv, done.sheet_md, done.morphology_json]
    if study is not None:
        from .study import STUDY_COPY

        record = Path(args.out) / "study.json"
        record.write_text(json.dumps(study.record(), indent=2, ensure_ascii=False) + "\n", encoding="utf-8")
        (Path(args.out) / STUDY_COPY).write_bytes(study.text.encode("utf-8"))
        written += [record, Path(args.out) / STUDY_COPY]
    written += [done.picture] if done.picture else []
    print("written: " + ", ".join(str(p) for p in written))
    print(f"open it: python -m mujoco.viewer --mjcf={done.mjcf} (the gait runs in Python, not in the file: "
          "stepped in the viewer the robot sinks; hexapod-gym render shows it walking)")
    return 0


def _add_export_command(sub) -> None:
    x = sub.add_parser("export", help="the design as a MuJoCo model (MJCF), a parameter sheet and a picture",
                       description="Write robot.xml (MJCF that compiles to the library's model exactly), "
                                   "parameters.csv / parameters.md (dimensions in mm, masses, spring-damper, gait, "
                                   "scenario), morphology.json and robot.png into a directory.")
    _add_morphology_args(x)
    x.add_argument("--out", required=True, metavar="DIR", help="output directory (created if needed)")
    x.add_argument("--scenario", default="flat", help="the scenario the model stands on (default flat)")
    x.add_argument("--width", type=_int_in(16, 1920), default=640, help="picture width [px]")
    x.add_argument("--height", type=_int_in(16, 1080), default=480, help="picture height [px]")
    x.add_argument("--no-picture", action="store_true", help="skip the rendered picture")
    x.set_defaults(func=cmd_export)


def cmd_instances(args) -> int:
    from ..instances import instances

    for inst in instances().values():
        scenarios = " + ".join(f"{w.weight:g}·{w.name}" if w.weight != 1 else w.name for w in inst.scenarios)
        print(f"{inst.id:18s} {inst.dimension:2d} parameters  {scenarios}")
    return 0


def cmd_verify(args) -> int:
    from .best_known import verify

    verdicts = verify(args.file)
    for v in verdicts:
        print(v.text())
    refuted = sum(not v.confirmed for v in verdicts)
    print(f"{len(verdicts) - refuted} of {len(verdicts)} claims confirmed"
          + (f", {refuted} refuted" if refuted else ""))
    return 1 if refuted else 0


def _add_benchmark_commands(sub) -> None:
    """``hexapod-gym instances`` and ``hexapod-gym verify``: the benchmark instances and best-known values."""
    i = sub.add_parser("instances", help="the benchmark instances (parameters × scenario set) by id",
                       description="List every benchmark instance: its id, the number of parameters it optimises "
                                   "(the others at the initial structure) and its weighted scenario set.")
    i.set_defaults(func=cmd_instances)
    v = sub.add_parser("verify", help="re-evaluate a best-known file's designs and check each claimed fitness",
                       description="Evaluate each row's design on its instance at its fidelity and confirm or refute "
                                   "the claimed fitness to the last bit; one line per row.  Exit status 1 when any "
                                   "claim is refuted.")
    v.add_argument("file", metavar="FILE", help="a best-known CSV (e.g. benchmarks/reference/best_known.csv)")
    v.set_defaults(func=cmd_verify)


def cmd_pareto(args) -> int:
    from .config import ParetoConfig
    from .pareto_run import run_pareto

    summary = run_pareto(ParetoConfig.from_args(args))
    print(f"non-dominated designs: {summary['front_size']} of {summary['n_evaluations']} evaluations; hypervolume "
          f"{summary['hypervolume']:.4g} (objectives / initial, reference {summary['reference_point'][0]:g}); "
          f"run directory: {summary['run_dir']}")
    return 0


def _add_run_args(p: argparse.ArgumentParser, *, budget: str, population: str, out: str) -> None:
    """The options of a run (``optimize``, ``pareto``): budget, population, where it runs, seed, run
    directory and resume, scenario set, protocol, output.  ``budget``, ``population``: their defaults, as
    help text; ``out``: the default run directory's name between the time and the seed."""
    p.add_argument("--budget", type=_int_in(1), help=f"number of evaluations (default {budget})")
    p.add_argument("--population", type=_int_in(2, MAX_POPULATION),
                   help=f"population / swarm size, 2…{MAX_POPULATION} (default {population})")
    p.add_argument("--workers", type=_int_in(1), help="parallel evaluations (default: 2; 1 with --executor serial); "
                   "may be changed on --resume")
    p.add_argument("--executor",
                   help=f"{DEFAULT_EXECUTOR} (default: this process, each generation stepped together on --workers "
                        "threads), serial, processes (--workers local processes), dask-local, or dask://HOST:PORT "
                        "of a running scheduler; may be "
                        "changed on --resume (e.g. when the Dask scheduler is gone): where the evaluations run does "
                        "not change any result")
    p.add_argument("--seed", type=_int_in(0, MAX_SEED), help="random seed (default 0)")
    p.add_argument("--out", metavar="RUN_DIR", help=f"run directory (default: runs/<time>-{out}-seed<seed>)")
    p.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run from its directory (its "
                   "config.json and store.sqlite); only --executor and --workers may be given with it, and --budget "
                   "with a larger budget to extend a finished run (for optimisers whose schedule does not depend on "
                   "the budget: pso, cmaes, random, ga, optuna:*, nsga2, nsga3, smsemoa, moead, mo-random)")
    p.add_argument("--study", metavar="FILE", help=_STUDY_HELP + " (with --resume: must be the run's own)")
    p.add_argument("--scenario", action="append", metavar="SCENARIO",
                   help="scenario set (repeatable; default: the paper's 2·flat + uphill30 + downhill30)")
    p.add_argument("--instance", metavar="ID", help="a benchmark instance: its parameters (the others at the initial "
                   "structure) and scenario set, e.g. step1-eq13, pair-flat (`hexapod-gym instances` lists them)")
    p.add_argument("--cycles", type=_cycles_type(), help=_cycles_help())
    p.add_argument("--quiet", action="store_true", help="no progress bar or progress lines")
    p.add_argument("--no-figures", action="store_true", help="skip the figures and renders")


def cmd_study_init(args) -> int:
    from ..study import study_init_text

    sys.stdout.write(study_init_text())
    return 0


def cmd_study_check(args) -> int:
    from ..study import load_study

    study = load_study(args.file)
    differs = study.differences()
    print(f"study {study.name!r} ({args.file}, sha256 {study.sha256[:12]}…): {len(study.free)} free parameters, "
          f"{len(study.scenarios)} scenarios; {len(differs)} value(s) differ from the paper's study")
    for key, change in differs.items():
        print(f"  {key}: {change['value']!r} (paper: {change['default']!r})")
    return 0


def _add_study_parser(sub) -> None:
    """``hexapod-gym study init``: the paper's study as a study file (``hexapod_gym.study``)."""
    s = sub.add_parser("study", help="design study files (the robot's constants, search space, scenarios, evaluation)",
                       description="Write or check design study files; give one to optimize, pareto, evaluate, "
                                   "validate, render and export with --study FILE.")
    actions = s.add_subparsers(dest="action", metavar="ACTION", required=True)
    init = actions.add_parser("init", help="print the paper's study, every value commented with its source",
                              description="Print the paper's study as a study file on stdout "
                                          "(hexapod-gym study init > study.yaml).")
    init.set_defaults(func=cmd_study_init)
    check = actions.add_parser("check", help="check a study file and list the values that differ from the paper's",
                               description="Read a study file with every check the commands make (a bad file: a "
                                           "one-line error, exit status 2) and list what differs from the paper's.")
    check.add_argument("file", metavar="FILE", help="the study file")
    check.set_defaults(func=cmd_study_check)


def _add_pareto_parser(sub) -> None:
    """``hexapod-gym pareto``: the multi-objective run (``hexapod_gym.app.pareto_run``)."""
    m = sub.add_parser("pareto", help="the Pareto front of energy, rotation and torque differences",
                       description="Optimise the 19 parameters on Eq. 12's objectives as a vector (NSGA-II by "
                                   "default) and write a run directory: store, history, the non-dominated set "
                                   "(front.csv), hypervolume over evaluations, figures and renders.")
    m.add_argument("--optimizer", help="nsga2 (default), nsga3, smsemoa, moead, mo-random, or any registered "
                   "optimiser (a single-objective one minimises Eq. 13)")
    _add_run_args(m, budget="30 generations of the population", population="40", out="pareto-<optimizer>")
    m.add_argument("--objective", action="append", metavar="NAME",
                   help="an objective (repeatable; default: energy, rotation, torque — Eq. 12's)")
    m.add_argument("--constraints", action="store_true", help="tell the optimiser the premises as constraints "
                   "(nsga2, nsga3, smsemoa, moead: feasibility first) and take the front of the feasible designs")
    m.add_argument("--optimum", metavar="SUMMARY_JSON", help="mark this design (e.g. an optimize run's "
                   "summary.json: the scalar Eq. 12 optimum) on the front")
    m.set_defaults(func=cmd_pareto)


# ---------------------------------------------------------------------------------------------- store-export
def _store_path(run: str) -> Path:
    source = Path(run)
    return source / "store.sqlite" if source.is_dir() else source


def cmd_store_export(args) -> int:
    store_path = _store_path(args.run)
    with RunStore.open(store_path) as store:  # read-only; a damaged store is refused, naming its first problem
        out = store.export(args.out)
        n = store.count()
    print(f"exported the {n} evaluations of {store_path} to {out} (one self-contained file)")
    return 0


def cmd_store_check(args) -> int:
    store_path = _store_path(args.run)
    with RunStore.open(store_path) as store:  # read-only: checking changes nothing
        problems = store.problems()
        n = store.count()
    for problem in problems:
        print(f"{store_path}: {problem}")
    if problems:
        return EXIT_USER_ERROR
    print(f"{store_path}: healthy ({n} evaluations, every row and the checkpoint match their checksums)")
    return 0


def _add_store_export(sub) -> None:
    x = sub.add_parser("store-export", help="copy a run's store into one self-contained file",
                       description="Copy RUN_DIR/store.sqlite (or a store file) into OUT with SQLite's backup API: "
                                   "a consistent snapshot, even of a running run, in one file without -wal.")
    x.add_argument("run", metavar="RUN_DIR", help="a run directory or a store file")
    x.add_argument("out", metavar="OUT", help="the file to write (must not exist)")
    x.set_defaults(func=cmd_store_export)
    c = sub.add_parser("store-check", help="check a run's store: every row's checksum, the checkpoint, the chain",
                       description="Read RUN_DIR/store.sqlite (or a store file) without changing it and print one "
                                   "line per problem: SQLite's own check, each evaluation row and the checkpoint "
                                   "against their checksums, the digest of the told generations.  Exit status 0: "
                                   "healthy; 2: damaged (or not a run store).")
    c.add_argument("run", metavar="RUN_DIR", help="a run directory or a store file")
    c.set_defaults(func=cmd_store_check)


# ---------------------------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    from .. import __version__

    p = _Parser(
        prog="hexapod-gym",
        description="Structural optimisation of the Szabad(ka)-III hexapod (Burkus et al., Machines 2022) on MuJoCo.")
    p.add_argument("--version", action="version", version=f"hexapod-gym {__version__}")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    o = sub.add_parser("optimize", help="optimise the morphology (the main job)",
                       description="Optimise the 19 parameters on the paper's 3-scenario fitness (Eq. 13) and write a "
                                   "run directory: store, history (CSV, Parquet), summary.json and figures.  The run "
                                   "directory is printed first; progress goes to stderr.")
    o.add_argument("--optimizer", help="a registered optimiser: two-step (default), pso, cmaes, ga, "
                   "random, ng:<nevergrad name>, optuna:<Optuna sampler>, or a plugin")
    o.add_argument("--inner", help="the inner optimiser of two-step (default: pso)")
    _add_run_args(o, budget=f"{DEFAULT_BUDGET}",
                  population=f"{DEFAULT_POPULATION}, --paper 80; cmaes: its own 4 + 3 ln d unless given",
                  out="<optimizer>")
    o.add_argument("--fidelity", metavar="NAME", help=f"a named fidelity level: {', '.join(FIDELITIES)} (default: "
                   "the converged settings; each level an integrator, step, measured cycles and scenario set); "
                   "--cycles and --scenario may not set otherwise what it sets")
    o.add_argument("--paper", action="store_true",
                   help="the paper's settings: PSO 80 particles × 30 generations per step")
    o.set_defaults(func=cmd_optimize)

    e = sub.add_parser("evaluate", help="evaluate a morphology on scenarios",
                       description="Print every objective and the fitness of a morphology, per scenario, and the "
                                   "initial structure's value on the same set.")
    _add_morphology_args(e)
    e.add_argument("--scenario", action="append", default=[], metavar="SCENARIO",
                   help="a name (flat, uphill30, payload1.0kg, ...), a Gymnasium id, or "
                        "slope_deg=…,payload_kg=…[,weight=…] (repeatable; default: the paper's set)")
    e.add_argument("--cycles", type=_cycles_type(), help=_cycles_help())
    e.add_argument("--json", action="store_true", help="print JSON instead of a table")
    e.set_defaults(func=cmd_evaluate)

    v = sub.add_parser("validate", help="the paper's 54-scenario check with paired t-tests",
                       description="Original structure against the given one on slopes −40…40° × payloads 0…2.5 kg, "
                                   "paired t-tests of the raw objectives. " + _VALIDATE_ROWS)
    _add_morphology_args(v)
    v.add_argument("--workers", type=_int_in(1), default=2, help="parallel processes (default 2)")
    v.add_argument("--cycles", type=_cycles_type(), help=_cycles_help())
    v.add_argument("--out", metavar="DIR", help="write the per-scenario table and the tests as CSV here")
    v.add_argument("--quiet", action="store_true", help="no progress bar")
    v.add_argument("--quick", action="store_true", help="a smoke test: 6 of the 54 scenarios (every 9th), 1 measured "
                   "cycle")
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("render", help="a picture or a video of a morphology walking",
                       description="Render offscreen (MUJOCO_GL=egl on headless Linux).  A video holds the episode of "
                                   "one evaluation with measured_cycles=1: settling, one warm-up gait cycle and one "
                                   "measured cycle, unless --seconds cuts it short.")
    _add_morphology_args(r)
    r.add_argument("--scenario", default="flat")
    r.add_argument("--out", required=True, help="output file: .png/.jpg (a picture) or .mp4/.gif (a video)")
    r.add_argument("--width", type=_int_in(16, 1920), default=640)
    r.add_argument("--height", type=_int_in(16, 1080), default=480)
    r.add_argument("--fps", type=_int_in(1, 100), default=25,
                   help="video frame rate, a divisor of the 100 Hz control rate (default 25)")
    r.add_argument("--seconds", type=_real(), help="video length [s] (default: settle, one warm-up and one "
                   "measured cycle)")
    r.add_argument("--at", type=_real(), default=1.0, help="time of the picture [s]")
    r.add_argument("--quiet", action="store_true", help="no progress bar")
    r.set_defaults(func=cmd_render)

    _add_pareto_parser(sub)
    _add_study_parser(sub)

    s = sub.add_parser("scenarios", help="the registered scenario ids", description="List the Gymnasium ids.")
    s.set_defaults(func=cmd_scenarios)
    _add_export_command(sub)
    _add_store_export(sub)
    _add_benchmark_commands(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    try:
        args = parser.parse_args(argv)
    except SystemExit as exc:  # a usage error has been printed (one line, by _Parser.error); --help exits 0
        if exc.code == EXIT_USER_ERROR:
            return EXIT_USER_ERROR
        raise
    try:
        with warnings.catch_warnings():
            warnings.showwarning = _one_line_warning
            return args.func(args)
    except MemoryError as exc:  # an allocation a bad number asked for (NumPy's names its size)
        msg = str(exc).splitlines()[0] if str(exc) else "no detail"
        print(f"hexapod-gym {args.command}: error: out of memory ({msg}); a smaller --population, --budget or "
              f"--cycles needs less", file=sys.stderr)
        return EXIT_USER_ERROR
    except Exception as exc:  # noqa: BLE001 - sorted into the user's mistakes and bugs
        if not _is_user_error(exc):
            raise  # a bug: its traceback
        # OSError: missing/unreadable files, an unreachable Dask scheduler; DatabaseError: a corrupt store
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"hexapod-gym {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"hexapod-gym {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
