"""The ``hexapod-gym`` command: optimise, evaluate, validate, render, list scenarios.

Errors a user can make (unknown parameter, bad value, missing or malformed file, unknown scenario or
optimiser) end with a one-line message on stderr and exit status 2, without a traceback.
"""

from __future__ import annotations

import argparse
import json
import sqlite3
import sys
from pathlib import Path

__all__ = ["main", "build_parser"]

EXIT_USER_ERROR = 2


class _UserError(Exception):
    pass


def _add_morphology_args(p: argparse.ArgumentParser) -> None:
    g = p.add_argument_group("morphology (default: the paper's initial structure)")
    g.add_argument("--initial", action="store_true", help="the paper's initial structure (Table 2)")
    g.add_argument("--paper-optimum", nargs="?", const="two_step_second_120x40", metavar="COLUMN",
                   help="a parameter set of the paper's Table 7 (default column: two_step_second_120x40)")
    g.add_argument("--file", metavar="PATH", help="a JSON/YAML mapping of parameter names to values, or a run's summary.json")
    g.add_argument("--set", action="append", default=[], metavar="NAME=VALUE",
                   help="override one parameter, SI units (repeatable)")


def _morphology(args):
    from .morphology_io import resolve_morphology

    return resolve_morphology(initial=args.initial, paper=args.paper_optimum, file=args.file, assignments=args.set)


def _scenarios(names):
    from .evaluate import scenario_set

    return scenario_set(names)


# ---------------------------------------------------------------------------------------------- commands
def cmd_scenarios(args) -> int:
    from .scenarios import CATALOGUE, GENERIC_ID, PAPER_SET

    print(f"{'id':<28} {'name':<16} {'slope [deg]':>11} {'payload [kg]':>12} {'friction':>8}  gait")
    for s in CATALOGUE:
        sc = s.scenario
        print(f"{s.env_id:<28} {s.name:<16} {sc.slope_deg:>11g} {sc.payload_kg:>12g} {sc.friction:>8g}  {sc.gait}")
    print(f"{GENERIC_ID:<28} {'(generic)':<16} {'slope_deg=':>11} {'payload_kg=':>12} {'friction=':>8}  gait=")
    print("paper optimisation set (Eq. 13): " + " + ".join(f"{w.weight:g}·{w.name}" for w in PAPER_SET))
    return 0


def cmd_evaluate(args) -> int:
    import pandas as pd

    from .evaluate import evaluate
    from .fitness import Settings

    m = _morphology(args)
    settings = Settings(measured_cycles=args.cycles) if args.cycles is not None else Settings()
    res = evaluate(m, _scenarios(args.scenario), settings)
    df = res.to_frame()
    cols = ["scenario", "weight", "energy", "cost_of_transport", "rotation", "torque", "dexterity", "translation",
            "vibration", "mass", "speed", "fitness", "flags"]
    if args.json:
        print(json.dumps({"morphology": m.to_dict(), "multi_fitness": res.multi_fitness,
                          "scenarios": df.to_dict(orient="records")}, indent=2, default=float))
        return 0
    with pd.option_context("display.width", 200, "display.max_columns", 30, "display.float_format", "{:.5g}".format):
        print(df[cols].to_string(index=False))
    print(f"multi-scenario fitness: {res.multi_fitness:.6g}  (initial structure: 12 on the paper's set)")
    print("units: energy J/m, rotation deg, torque N·m, translation m, vibration m/s², mass kg, speed m/s")
    return 0


def cmd_validate(args) -> int:
    import pandas as pd

    from .validation import PAPER_SLOPE_COEFFICIENT, validate

    from .fitness import Settings

    m = _morphology(args)
    res = validate(m, settings=Settings(measured_cycles=args.cycles) if args.cycles is not None else Settings(),
                   n_workers=args.workers)
    with pd.option_context("display.width", 200, "display.float_format", "{:.4g}".format):
        print(res.tests.to_string(index=False))
    print(f"slope coefficient of the energy: fitted {res.fitted_slope_coefficient:.3g} J/m/deg "
          f"(paper: {PAPER_SLOPE_COEFFICIENT:g}); scenarios excluded (a structure fell, diverged or made no progress): {res.excluded}")
    if args.out:
        out = Path(args.out)
        out.mkdir(parents=True, exist_ok=True)
        res.table.to_csv(out / "validation_scenarios.csv", index=False)
        res.tests.to_csv(out / "validation_tests.csv", index=False)
        print(f"written: {out / 'validation_scenarios.csv'}, {out / 'validation_tests.csv'}")
    return 0


def cmd_render(args) -> int:
    from .render import save_picture, save_video, snapshot, walk_frames

    m = _morphology(args)
    ws = _scenarios([args.scenario])[0]
    out = Path(args.out)
    suffix = out.suffix.lower()
    if suffix in (".png", ".jpg", ".jpeg"):
        save_picture(out, snapshot(m, ws.scenario, width=args.width, height=args.height, at_s=args.at))
    elif suffix in (".mp4", ".gif"):
        frames = walk_frames(m, ws.scenario, width=args.width, height=args.height, fps=args.fps,
                             seconds=args.seconds)
        save_video(out, frames, fps=args.fps)
    else:
        raise ValueError(f"--out must end in .png, .jpg, .mp4 or .gif, got {out.name!r}")
    print(f"written: {out}")
    return 0


def cmd_optimize(args) -> int:
    from .runs import run_optimization

    summary = run_optimization(args)
    print(f"best multi-scenario fitness: {summary['best_fitness']:.6g} (initial structure: "
          f"{summary['initial_fitness']:.6g}); run directory: {summary['run_dir']}")
    return 0


# ---------------------------------------------------------------------------------------------- store-export
def cmd_store_export(args) -> int:
    from optimizers.store import RunStore

    source = Path(args.run)
    store_path = source / "store.sqlite" if source.is_dir() else source
    with RunStore.open(store_path) as store:
        out = store.export(args.out)
        n = store.count()
    print(f"exported the {n} evaluations of {store_path} to {out} (one self-contained file)")
    return 0


def _add_store_export(sub) -> None:
    x = sub.add_parser("store-export", help="copy a run's store into one self-contained file",
                       description="Copy RUN_DIR/store.sqlite (or a store file) into OUT with SQLite's backup API: "
                                   "a consistent snapshot, even of a running run, in one file without -wal.")
    x.add_argument("run", metavar="RUN_DIR", help="a run directory or a store file")
    x.add_argument("out", metavar="OUT", help="the file to write (must not exist)")
    x.set_defaults(func=cmd_store_export)


# ---------------------------------------------------------------------------------------------- parser
def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(
        prog="hexapod-gym",
        description="Structural optimisation of the Szabad(ka)-III hexapod (Burkus et al., Machines 2022) on MuJoCo.")
    sub = p.add_subparsers(dest="command", metavar="COMMAND", required=True)

    o = sub.add_parser("optimize", help="optimise the morphology (the main job)",
                       description="Optimise the 19 parameters on the paper's 3-scenario fitness (Eq. 13) and write a "
                                   "run directory: store, history (CSV, Parquet), summary.json and figures.")
    o.add_argument("--optimizer", help="a registered optimiser: two-step (default), pso, cmaes, ga, "
                   "random, ng:<nevergrad name>, or a plugin")
    o.add_argument("--inner", help="the inner optimiser of two-step (default: pso)")
    o.add_argument("--budget", type=int, help="number of evaluations (default: about 10 minutes on 2 cores)")
    o.add_argument("--population", type=int, help="population / swarm size (default 40, --paper 80; cmaes: its own "
                   "4 + 3 ln d unless given)")
    o.add_argument("--workers", type=int, help="parallel evaluations (default: 2; 1 with --executor serial)")
    o.add_argument("--executor",
                   help="processes (default), serial, dask-local, or dask://HOST:PORT of a running scheduler")
    o.add_argument("--seed", type=int, help="random seed (default 0)")
    o.add_argument("--out", metavar="RUN_DIR", help="run directory (default: runs/<time>-<optimizer>-seed<seed>)")
    o.add_argument("--resume", metavar="RUN_DIR", help="continue an interrupted run from its directory")
    o.add_argument("--paper", action="store_true", help="the paper's settings: PSO 80 particles × 30 generations per step")
    o.add_argument("--scenario", action="append", metavar="SCENARIO",
                   help="scenario set (repeatable; default: the paper's 2·flat + uphill30 + downhill30)")
    o.add_argument("--cycles", type=int, help="measured gait cycles per evaluation (default 3)")
    o.add_argument("--quiet", action="store_true", help="no progress bar")
    o.add_argument("--no-figures", action="store_true", help="skip the figures and renders")
    o.set_defaults(func=cmd_optimize)

    e = sub.add_parser("evaluate", help="evaluate a morphology on scenarios",
                       description="Print every objective and the fitness of a morphology, per scenario.")
    _add_morphology_args(e)
    e.add_argument("--scenario", action="append", default=[], metavar="SCENARIO",
                   help="a name (flat, uphill30, payload1.0kg, ...), a Gymnasium id, or slope_deg=…,payload_kg=…[,weight=…] "
                        "(repeatable; default: the paper's set)")
    e.add_argument("--cycles", type=int, help="measured gait cycles (default 3)")
    e.add_argument("--json", action="store_true", help="print JSON instead of a table")
    e.set_defaults(func=cmd_evaluate)

    v = sub.add_parser("validate", help="the paper's 54-scenario check with paired t-tests",
                       description="Original structure against the given one on slopes −40…40° × payloads 0…2.5 kg.")
    _add_morphology_args(v)
    v.add_argument("--workers", type=int, default=2)
    v.add_argument("--cycles", type=int, help="measured gait cycles (default 3)")
    v.add_argument("--out", metavar="DIR", help="write the per-scenario table and the tests as CSV here")
    v.set_defaults(func=cmd_validate)

    r = sub.add_parser("render", help="a picture or a video of a morphology walking",
                       description="Render offscreen (MUJOCO_GL=egl on headless Linux).")
    _add_morphology_args(r)
    r.add_argument("--scenario", default="flat")
    r.add_argument("--out", required=True, help="output file: .png/.jpg (a picture) or .mp4/.gif (a video)")
    r.add_argument("--width", type=int, default=640)
    r.add_argument("--height", type=int, default=480)
    r.add_argument("--fps", type=int, default=25, help="video frame rate, a divisor of the 100 Hz control rate (default 25)")
    r.add_argument("--seconds", type=float, help="video length [s] (default: the whole protocol)")
    r.add_argument("--at", type=float, default=1.0, help="time of the picture [s]")
    r.set_defaults(func=cmd_render)

    s = sub.add_parser("scenarios", help="the registered scenario ids", description="List the Gymnasium ids.")
    s.set_defaults(func=cmd_scenarios)
    _add_store_export(sub)
    return p


def main(argv=None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return args.func(args)
    except (ValueError, OSError, sqlite3.DatabaseError, _UserError) as exc:
        # OSError: missing/unreadable files, an unreachable Dask scheduler; DatabaseError: a corrupt store
        msg = str(exc).splitlines()[0] if str(exc) else type(exc).__name__
        print(f"hexapod-gym {args.command}: error: {msg}", file=sys.stderr)
        return EXIT_USER_ERROR
    except KeyboardInterrupt:
        print(f"hexapod-gym {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
