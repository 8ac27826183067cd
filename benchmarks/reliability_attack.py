"""Attack of the application side: bad input through the API, the env and the CLI; fuzzed morphologies;
determinism across fresh processes; env abuse.  (The run store's crash and restart scenarios are attacked by
the optimiser side's tests.)

Every case states what must happen — a one-line ``ValueError`` (API, env) or exit status 2 with one line on
stderr and no traceback (CLI), a finite flagged result (fuzzing), the same bits (determinism), a clear error or
an unchanged state (abuse) — and counts as a failure otherwise.  "data lost": files or evaluations a case
destroyed or left behind (a run directory after a failed start, a store that a refused resume changed).

    python benchmarks/reliability_attack.py            # 120 fuzzed morphologies × 3 scenarios, 200 new bodies,
                                                       # 300 bits flipped in a store's rows
    python benchmarks/reliability_attack.py --quick    # 2 × 3, 5 and 20 (a test runs this)

Prints the table (category, attempts, failures, data lost) and every failure; exit status 1 if any failed.
"""

from __future__ import annotations

import argparse
import contextlib
import io
import json
import math
import os
import resource
import subprocess
import sys
import tempfile
import time
from pathlib import Path

import numpy as np

import hexapod_gym  # noqa: F401  (registers the ids)
from hexapod_gym import EvaluationSettings, Morphology, Scenario, evaluate
from hexapod_gym.app.cli import main as cli
from hexapod_gym.morphology import PARAMETER_NAMES, widened_box
from hexapod_gym.objectives import flags_text
from hexapod_gym.scenarios import as_weighted_scenarios, scenario_set

ROOT = Path(__file__).resolve().parents[1]


class Tally:
    def __init__(self):
        self.rows: dict[str, list[int]] = {}
        self.failures: list[str] = []
        self.notes: list[str] = []  # what was measured besides pass/fail

    def record(self, category: str, ok: bool, what: str, lost: int = 0) -> None:
        row = self.rows.setdefault(category, [0, 0, 0])
        row[0] += 1
        row[1] += not ok
        row[2] += lost
        if not ok or lost:
            self.failures.append(f"[{category}] {what}")

    def table(self) -> str:
        lines = [f"{'category':<22} {'attempts':>8} {'failures':>8} {'data lost':>9}"]
        for cat, (n, bad, lost) in self.rows.items():
            lines.append(f"{cat:<22} {n:>8} {bad:>8} {lost:>9}")
        total = [sum(r[i] for r in self.rows.values()) for i in range(3)]
        lines.append(f"{'total':<22} {total[0]:>8} {total[1]:>8} {total[2]:>9}")
        return "\n".join(lines)


def _raises_one_line(fn, *words) -> tuple[bool, str]:
    try:
        fn()
    except (ValueError, TypeError) as exc:  # TypeError: the type of an argument (the API names it)
        msg = str(exc)
        return ("\n" not in msg and all(w in msg for w in words)), msg
    except Exception as exc:  # noqa: BLE001  (another type is a failure to report)
        return False, f"{type(exc).__name__}: {exc}"
    return False, "accepted"


# ---------------------------------------------------------------------------------------------- API
def api_cases():
    vec = Morphology().to_vector()
    return [
        ("Morphology(bogus=1)", lambda: Morphology(bogus=1), ["bogus"]),
        ("Morphology(body_height=10**400)", lambda: Morphology(body_height=10**400), ["body_height", "float"]),
        ("Morphology(body_height=nan)", lambda: Morphology(body_height=math.nan), ["body_height"]),
        ("Morphology(body_height=-0.1)", lambda: Morphology(body_height=-0.1), ["body_height", "valid range"]),
        ("Morphology(body_height='0.1')", lambda: Morphology(body_height="0.1"), ["body_height"]),
        ("Morphology(body_height=True)", lambda: Morphology(body_height=True), ["body_height"]),
        ("from_vector(numeric strings)", lambda: Morphology.from_vector([str(v) for v in vec]), ["19 real numbers"]),
        ("from_vector(bools)", lambda: Morphology.from_vector([True] * 19), ["19 real numbers"]),
        ("from_vector(18 values)", lambda: Morphology.from_vector(vec[:18]), ["shape"]),
        ("from_vector(10**400 ints)", lambda: Morphology.from_vector([10**400] * 19), ["float"]),
        ("coerce('body_height=0.1')", lambda: Morphology.coerce("body_height=0.1"), ["string"]),
        ("from_mapping(femur=…)", lambda: Morphology.from_mapping({"femur": 0.1}), ["femur"]),
        ("Scenario(slope_deg=60)", lambda: Scenario(slope_deg=60), ["slope_deg"]),
        ("Scenario(slope_deg=10**400)", lambda: Scenario(slope_deg=10**400), ["slope_deg"]),
        ("Scenario(gait='gallop')", lambda: Scenario(gait="gallop"), ["gallop"]),
        ("Scenario(friction=0)", lambda: Scenario(friction=0), ["friction"]),
        ("weight '2'", lambda: as_weighted_scenarios([("flat", "2")]), ["weight"]),
        ("weight True", lambda: as_weighted_scenarios([("flat", True)]), ["weight"]),
        ("weight 10**400", lambda: as_weighted_scenarios([("flat", 10**400)]), ["weight"]),
        ("weight -1", lambda: as_weighted_scenarios([("flat", -1.0)]), ["weight"]),
        ("scenarios=5", lambda: as_weighted_scenarios(5), ["scenarios"]),
        ("custom scenario slope_deg=1_0", lambda: scenario_set(["slope_deg=1_0"]), ["slope_deg"]),
        ("EvaluationSettings(measured_cycles=100000)", lambda: EvaluationSettings(measured_cycles=100000),
         ["measured_cycles"]),
        ("EvaluationSettings(measured_cycles=1.5)", lambda: EvaluationSettings(measured_cycles=1.5),
         ["measured_cycles"]),
        ("EvaluationSettings(weights={'energy': '1'})", lambda: EvaluationSettings(weights={"energy": "1"}),
         ["energy"]),
        ("EvaluationSettings(weights={'speed': 1})", lambda: EvaluationSettings(weights={"speed": 1.0}), ["speed"]),
        ("EvaluationSettings(fall_penalty=10**400)", lambda: EvaluationSettings(fall_penalty=10**400),
         ["fall_penalty"]),
        ("evaluate(settings='x')", lambda: evaluate(settings="x"), ["settings"]),
        ("evaluate(morphology='x')", lambda: evaluate("x"), ["morphology"]),
        ("EvaluationSettings(weights={})", lambda: EvaluationSettings(weights={}), ["weights", "> 0"]),
        ("EvaluationSettings(all-zero weights)", lambda: EvaluationSettings(weights={"energy": 0, "torque": 0}),
         ["weights", "> 0"]),
        ("EvaluationSettings(cycle_period_s=1e5)", lambda: EvaluationSettings(cycle_period_s=1e5),
         ["cycle_period_s"]),
        ("EvaluationSettings(cycle_period_s=1100)", lambda: EvaluationSettings(cycle_period_s=1100),
         ["cycle_period_s"]),
        ("EvaluationSettings(fall_penalty=True)", lambda: EvaluationSettings(fall_penalty=True), ["fall_penalty"]),
        ("from_mapping({}, base='initial')", lambda: Morphology.from_mapping({}, base="initial"), ["base"]),
        ("scenario weights all zero", lambda: scenario_set(["slope_deg=0,weight=0"]), ["weight > 0"]),
        ("minimize(progress='no')", lambda: _minimize(progress="no"), ["progress"]),
        ("minimize(n_workers=0)", lambda: _minimize(n_workers=0), ["n_workers"]),
        ("minimize(n_workers=2.0)", lambda: _minimize(n_workers=2.0), ["n_workers"]),
        ("minimize(options={'seed': 1})", lambda: _minimize(options={"seed": 1}), ["seed"]),
        ("validate(n_workers=2.0)", lambda: _validate_call(n_workers=2.0), ["n_workers"]),
    ]


def _minimize(**kwargs):
    import optimizers

    return optimizers.minimize(optimizers.QuadraticProblem(3), 4, **{"optimizer": "random", "progress": False,
                                                                      **kwargs})


def _validate_call(**kwargs):
    from hexapod_gym.validation import validate

    return validate(Morphology(), **kwargs)


def attack_api(t: Tally) -> None:
    for what, fn, words in api_cases():
        ok, msg = _raises_one_line(fn, *words)
        t.record("api input", ok, f"{what}: {msg}")


# ---------------------------------------------------------------------------------------------- env
def attack_env(t: Tally) -> None:
    import gymnasium as gym

    def make(**kw):
        return gym.make("Szabadka3-Flat-v0", **{"measured_cycles": 1, **kw})
    for what, kw, words in [("reset_noise_scale=True", dict(reset_noise_scale=True), ["reset_noise_scale"]),
                            ("reset_noise_scale=1", dict(reset_noise_scale=1.0), ["reset_noise_scale"]),
                            ("control='torque'", dict(control="torque"), ["control"]),
                            ("width=10**6", dict(width=10**6), ["width"]),
                            ("camera_id and camera_name", dict(camera_id=0, camera_name="track"), ["camera"]),
                            ("measured_cycles=10**6", dict(measured_cycles=10**6), ["measured_cycles"]),
                            ("weights={'x': 1}", dict(weights={"x": 1}), ["'x'"]),
                            ("render_mode='video'", dict(render_mode="video"), ["render_mode"]),
                            ("slope_deg on a named id", dict(slope_deg=10), ["fixes"]),
                            ("action_scale=True", dict(action_scale=True), ["action_scale"]),
                            ("cycle_period_s=1100", dict(cycle_period_s=1100), ["cycle_period_s"])]:
        ok, msg = _raises_one_line(lambda kw=kw: make(**kw), *words)
        t.record("env input", ok, f"{what}: {msg}")
    env = make()
    env.reset(seed=0)
    zeros = np.zeros(24, np.float32)
    for what, action, words in [("bool action", np.zeros(24, bool), ["booleans"]),
                                ("list of bools", [False] * 24, ["booleans"]),
                                ("string action", ["0"] * 24, ["24 real numbers"]),
                                ("23 values", np.zeros(23, np.float32), ["shape"]),
                                ("nan", np.r_[zeros[:23], np.nan], ["finite"]),
                                ("out of range", np.full(24, 2.0, np.float32), ["outside the action space"]),
                                ("inf", np.full(24, np.inf), ["finite"])]:
        ok, msg = _raises_one_line(lambda action=action: env.step(action), *words)
        t.record("env input", ok and env.unwrapped.simulation.periods_run == 0, f"{what}: {msg}")
    for what, opts, words in [("unknown option", {"seed": 1}, ["unknown reset option"]),
                              ("bad morphology", {"morphology": {"body_height": -1}}, ["body_height"]),
                              ("morphology string", {"morphology": "tall"}, ["string"]),
                              ("options a list", ["morphology"], ["options"])]:
        ok, msg = _raises_one_line(lambda opts=opts: env.reset(options=opts), *words)
        t.record("env input", ok, f"reset {what}: {msg}")


# ---------------------------------------------------------------------------------------------- CLI
def _cli(argv, cwd: Path) -> tuple[int, str]:
    err = io.StringIO()
    old = os.getcwd()
    os.chdir(cwd)
    try:
        with contextlib.redirect_stderr(err), contextlib.redirect_stdout(io.StringIO()):
            try:
                code = cli(argv)
            except SystemExit as exc:
                code = exc.code
            except Exception as exc:  # noqa: BLE001  (a traceback: the case fails)
                code = f"uncaught {type(exc).__name__}"
                print(f"Traceback: {type(exc).__name__}: {exc}", file=sys.stderr)
    finally:
        os.chdir(old)
    return code, err.getvalue()


def attack_cli(t: Tally, tmp: Path) -> None:
    (tmp / "m.csv").write_text("name,value\nbody_height,0.1\n")
    (tmp / "huge.json").write_text('{"body_height": 1' + "0" * 400 + "}")
    (tmp / "bad.json").write_text("{")
    (tmp / "list.json").write_text("[0.1]")
    cases = [
        ["evaluate", "--set", "femur=0.1"], ["evaluate", "--set", "body_height=abc"],
        ["evaluate", "--set", "body_height=1_0"], ["evaluate", "--set", "body_height=nan"],
        ["evaluate", "--set", "body_height=1e400"], ["evaluate", "--set", "body_height"],
        ["evaluate", "--file", "m.csv"], ["evaluate", "--file", "huge.json"], ["evaluate", "--file", "bad.json"],
        ["evaluate", "--file", "list.json"], ["evaluate", "--file", "missing.json"], ["evaluate", "--file", ""],
        ["evaluate", "--paper-optimum", ""], ["evaluate", "--paper-optimum", "best"],
        ["evaluate", "--initial", "--paper-optimum"], ["evaluate", "--scenario", "moon"],
        ["evaluate", "--scenario", "slope_deg=1_0"], ["evaluate", "--scenario", "slope_deg=50"],
        ["evaluate", "--scenario", "flat,weight=x"], ["evaluate", "--cycles", "1.5"],
        ["evaluate", "--cycles", "100000"], ["evaluate", "--cycles", "0"],
        ["validate", "--workers", "0"], ["validate", "--quick", "--cycles", "2"],
        ["render", "--out", "x.bmp"], ["render", "--out", "x.mp4", "--fps", "30"],
        ["render", "--out", "x.png", "--at", "99"], ["render", "--out", "x.png", "--width", "5"],
        ["optimize", "--seed", "-1"], ["optimize", "--seed", "1.5"], ["optimize", "--budget", "0"],
        ["optimize", "--budget", "3", "--cycles", "1", "--scenario", "flat"], ["optimize", "--workers", "0"],
        ["optimize", "--population", "1"], ["optimize", "--optimizer", "simplex"],
        ["optimize", "--optimizer", "pso", "--inner", "ga"], ["optimize", "--executor", "threads"],
        ["optimize", "--executor", "dask://scheduler"], ["optimize", "--cycles", "100000"],
        ["optimize", "--scenario", "slope_deg=30,friction=0.05", "--cycles", "1"],
        ["optimize", "--resume", "no/such/run"], ["optimize", "--resume", "runs/x", "--budget", "10"],
        ["nosuchcommand"], [],
        # other scripts' digits are not ASCII decimal literals
        ["evaluate", "--set", "body_height=٠.١"], ["evaluate", "--set", "body_height=０.１"],
        ["evaluate", "--cycles", "١"], ["evaluate", "--cycles", "１"], ["optimize", "--budget", "١٢"],
        ["render", "--out", "x.png", "--at", "nan"], ["evaluate", "--scenario", "slope_deg=٣٠"],
        ["evaluate", "--scenario", "slope_deg=0,weight=0"],
        ["optimize", "--population", "100000000"], ["optimize", "--inner", "nsga2"],
        ["optimize", "--optimizer", "nsga2"], ["store-check", "no/such/store.sqlite"],
    ]
    for argv in cases:
        before = set(tmp.rglob("*"))
        code, err = _cli(argv, tmp)
        left = set(tmp.rglob("*")) - before
        ok = code == 2 and err.count("\n") == 1 and "Traceback" not in err
        t.record("cli input", ok, f"{' '.join(argv) or '(no arguments)'} → exit {code}: {err.strip()}", lost=len(left))


def attack_run_dirs(t: Tally, tmp: Path) -> None:
    cfg = {"optimizer": "pso", "options": {}, "budget": 4, "seed": 0, "workers": 1, "executor": "serial",
           "scenarios": ["flat"], "measured_cycles": 1}
    for what, content in [("missing key", {k: v for k, v in cfg.items() if k != "budget"}),
                          ("wrong type", dict(cfg, workers="1")), ("not JSON", None), ("store missing", cfg)]:
        run = tmp / f"resume-{what.replace(' ', '-')}"
        run.mkdir()
        (run / "config.json").write_text("{" if content is None else json.dumps(content))
        if what != "store missing":
            (run / "store.sqlite").write_bytes(b"")
        before = {p.name: p.stat().st_size for p in run.iterdir()}
        code, err = _cli(["optimize", "--resume", str(run), "--quiet", "--no-figures"], tmp)
        after = {p.name: p.stat().st_size for p in run.iterdir()}
        ok = code == 2 and err.count("\n") == 1 and ("config.json" in err or "store.sqlite" in err)
        t.record("run directory", ok, f"resume with {what} → exit {code}: {err.strip()}",
                 lost=int(before != after))
    # a complete run, resumed: nothing recomputed, nothing lost
    run = tmp / "complete"
    code, err = _cli(["optimize", "--optimizer", "pso", "--budget", "4", "--population", "2", "--scenario", "flat",
                      "--cycles", "1", "--executor", "serial", "--quiet", "--no-figures", "--out", str(run)], tmp)
    first = json.loads((run / "summary.json").read_text()) if code == 0 else {}
    code2, err2 = _cli(["optimize", "--resume", str(run), "--executor", "serial", "--quiet", "--no-figures"], tmp)
    again = json.loads((run / "summary.json").read_text()) if code2 == 0 else {}
    ok = code == 0 and code2 == 0 and again.get("best_fitness") == first.get("best_fitness")
    t.record("run directory", ok, f"resume of a complete run → exits {code}, {code2}: {err2.strip()[-200:]}",
             lost=max(0, first.get("n_evaluations", 0) - again.get("n_evaluations", 0)))


# ---------------------------------------------------------------------------------------------- store
def _hashes(*paths: Path) -> dict[str, str]:
    """SHA-256 of each file that exists (a store's main file, log and lock; a config.json)."""
    import hashlib

    return {str(p): hashlib.sha256(p.read_bytes()).hexdigest() for p in paths if p.exists()}


def _store_files(path: Path) -> list[Path]:
    return [Path(f"{path}{suffix}") for suffix in ("", "-wal", "-shm", "-lock")]


def attack_store(t: Tally, tmp: Path, n_flips: int, seed: int = 35) -> None:
    """A finished store with ``n_flips`` single bits flipped at random offsets of its evaluation rows (each
    in a fresh copy): every one must stop the resume with one line and leave the copy's files unchanged.
    Then the refusals: a resume of another run, a second writer, a damaged store; each leaves every file
    byte for byte as it was."""
    import shutil
    import sqlite3
    import struct

    import optimizers
    from optimizers.store import StoreError

    run = {"optimizer": "random", "options": {"popsize": 4}, "seed": 5, "progress": False}
    path = tmp / "finished.db"
    optimizers.minimize(optimizers.QuadraticProblem(3), 12, store=path, **run)
    data = path.read_bytes()
    db = sqlite3.connect(f"file:{path}?mode=ro", uri=True)
    rows = db.execute("SELECT x, parameters, objectives, digest, fitness, wall_time_s FROM evaluations").fetchall()
    db.close()
    positions = []
    for row in rows:  # the rows' bytes in the file: text columns and REALs (big-endian) that occur once
        for value in row:
            needle = value.encode() if isinstance(value, str) else struct.pack(">d", value)
            if len(needle) >= 8 and data.count(needle) == 1:
                positions.extend(range(data.index(needle), data.index(needle) + len(needle)))
    rng = np.random.default_rng(seed)
    for k in range(n_flips):
        offset, bit = int(rng.choice(positions)), int(rng.integers(8))
        copy = tmp / f"flip{k}.db"
        raw = bytearray(data)
        raw[offset] ^= 1 << bit
        copy.write_bytes(bytes(raw))
        before = _hashes(*_store_files(copy))
        try:
            optimizers.minimize(optimizers.QuadraticProblem(3), 12, store=copy, resume=True, **run)
            ok, msg = False, "resumed without a word"
        except StoreError as exc:
            ok, msg = "\n" not in str(exc) and "damaged" in str(exc), str(exc)
        except Exception as exc:  # noqa: BLE001  (another error is a failure to report)
            ok, msg = False, f"{type(exc).__name__}: {exc}"
        t.record("store damage", ok, f"bit {bit} of byte {offset} flipped: {msg[:160]}",
                 lost=int(_hashes(*_store_files(copy)) != before))

    # refusals: each leaves every file unchanged
    stopped = tmp / "stopped.db"
    optimizers.minimize(optimizers.QuadraticProblem(3), 12, store=stopped, callback=lambda info: True, **run)
    damaged = tmp / "damaged.db"
    shutil.copy(path, damaged)
    db = sqlite3.connect(damaged)
    db.execute("UPDATE evaluations SET objectives = replace(objectives, '1', '9') WHERE eval = 5")
    db.commit()
    db.close()

    def second_writer():
        with optimizers.RunStore.open(stopped, write=True):
            return optimizers.minimize(optimizers.QuadraticProblem(3), 12, store=stopped, resume=True, **run)

    for what, target, fn in [
        ("resume with another seed", stopped,
         lambda: optimizers.minimize(optimizers.QuadraticProblem(3), 12, store=stopped, resume=True,
                                     **{**run, "seed": 6})),
        ("resume of another problem", stopped,
         lambda: optimizers.minimize(optimizers.QuadraticProblem(4), 12, store=stopped, resume=True, **run)),
        ("a second writer", stopped, second_writer),
        ("resume of a damaged store", damaged, lambda: optimizers.resume(damaged, optimizers.QuadraticProblem(3),
                                                                       progress=False)),
        ("export of a damaged store", damaged,
         lambda: optimizers.RunStore.open(damaged).export(tmp / "never.db")),
    ]:
        before = _hashes(*_store_files(target))
        ok, msg = _raises_one_line(fn)
        changed = _hashes(*_store_files(target)) != before or (tmp / "never.db").exists()
        t.record("refusal", ok and not changed, f"{what}: {msg[:160]}{' (files changed)' if changed else ''}",
                 lost=int(changed))
    for what, name, content in [("store-export of a 0-byte file", "empty.db", b""),
                                ("store-export of a non-store", "junk", b"not a store")]:
        (tmp / name).write_bytes(content)
        listing = sorted(p.name for p in tmp.iterdir())
        code, err = _cli(["store-export", name, "out.db"], tmp)
        changed = (tmp / name).read_bytes() != content or sorted(p.name for p in tmp.iterdir()) != listing
        t.record("refusal", code == 2 and err.count("\n") == 1 and not changed, f"{what} → exit {code}: "
                 f"{err.strip()}", lost=int(changed))


# ---------------------------------------------------------------------------------------------- adapters
def attack_adapters(t: Tally) -> None:
    """Each adapter handed a point outside the box, a short vector, NaN, strings or bools: refused, never a
    number."""
    import optimizers

    problem = optimizers.QuadraticProblem(3)
    points = {"outside the box": [0.5, 0.5, 2.0], "short vector": [0.5, 0.5], "NaN": [0.5, float("nan"), 0.5],
              "strings": ["0.5", "0.5", "0.5"], "bools": [True, False, True], "a string": "0.5"}
    callers = {}
    try:
        from optimizers.integrations.ioh import IOHProblem

        callers["ioh"] = IOHProblem(problem)
    except ImportError:
        pass
    try:
        from optimizers.integrations.pymoo import PymooProblem

        pymoo_problem = PymooProblem(problem)
        callers["pymoo"] = lambda x: pymoo_problem.evaluate(x if isinstance(x, str) else [x])
    except ImportError:
        pass
    try:
        from optimizers.integrations.optuna import OptunaProblem

        optuna_problem = OptunaProblem(problem)
        callers["optuna"] = lambda x: optuna_problem.evaluate(
            x if isinstance(x, str) else dict(zip(problem.space.names, x)))
    except ImportError:
        pass
    for name, call in callers.items():
        for what, x in points.items():
            if name == "optuna" and what == "short vector":
                x = x[:2]  # a mapping missing one parameter
            ok, msg = _raises_one_line(lambda call=call, x=x: call(x))
            t.record("adapters", ok, f"{name} with {what}: {msg[:160]}")
    if "pymoo" in callers:
        for what, kwargs in [("executor='bogus'", {"executor": "bogus"}), ("n_workers=0", {"n_workers": 0})]:
            ok, msg = _raises_one_line(lambda kwargs=kwargs: PymooProblem(problem, **kwargs))
            t.record("adapters", ok, f"PymooProblem({what}): {msg[:160]}")
    for what, options in [("seed given twice", {"seed": 1}), ("x0 outside the cube", {"x0": {"x0": 2.0}}),
                          ("x0 with an unknown key", {"x0": {"bogus": 0.5}}), ("an unknown option", {"bogus": 1})]:
        try:
            import optuna  # noqa: F401
        except ImportError:
            break
        ok, msg = _raises_one_line(lambda options=options: _minimize(optimizer="optuna:CmaEsSampler",
                                                                     options=options))
        t.record("adapters", ok, f"optuna sampler options, {what}: {msg[:160]}")


# ---------------------------------------------------------------------------------------------- fuzzing
def attack_fuzz(t: Tally, n: int, seed: int = 2024) -> None:
    """``n`` morphologies drawn uniformly from the search box widened by half its width (cut to validity), each
    on the paper's three scenarios with one measured cycle."""
    from hexapod_gym.scenarios import PAPER_SET

    lo, hi = widened_box(0.5)
    rng = np.random.default_rng(seed)
    settings = EvaluationSettings(measured_cycles=1)
    from collections import Counter

    flags = Counter()
    for i in range(n):
        m = Morphology.from_vector(lo + rng.random(len(PARAMETER_NAMES)) * (hi - lo))
        try:
            res = evaluate(m, PAPER_SET, settings)
        except Exception as exc:  # noqa: BLE001
            t.record("fuzzed morphologies", False, f"#{i}: {type(exc).__name__}: {exc}")
            continue
        for ws in res.scenarios:
            obj = res.objectives[ws.name]
            values = [getattr(obj, k) for k in ("energy", "rotation", "torque", "translation", "vibration", "mass")]
            penalised = obj.fell or obj.diverged or obj.no_progress
            # the fitness is always finite; an objective is NaN only where the measured window has no sample
            # (a run that fell or diverged before it: objectives.py's rule), and such a run is flagged
            finite = math.isfinite(res.fitness[ws.name]) and (
                all(math.isfinite(v) for v in values) or ((obj.fell or obj.diverged) and obj.completed_fraction < 1))
            flagged = bool(res.flags[ws.name]) if penalised else True
            flags[flags_text(res.flags[ws.name]) or "walked"] += 1
            t.record("fuzzed rollouts", finite and flagged,
                     f"#{i} {ws.name}: fitness {res.fitness[ws.name]!r}, flags {res.flags[ws.name]}, "
                     f"objectives {values}")
    t.notes.append("fuzzed rollouts by flags: " + ", ".join(f"{k} {v}" for k, v in flags.most_common()))


# ---------------------------------------------------------------------------------------------- determinism
_PROBE = """
import gymnasium as gym, numpy as np, hexapod_gym
from hexapod_gym import Morphology, EvaluationSettings, evaluate
m = Morphology.from_vector(np.array({vector}))
out = [evaluate(m, "flat", EvaluationSettings(measured_cycles=1)).multi_fitness]
env = gym.make("Szabadka3-Uphill30-v0", measured_cycles=1, reward="dense", reset_noise_scale=0.02)
obs, _ = env.reset(seed=7)
ret = 0.0
for k in range(50):
    obs, r, *_ = env.step(np.full(24, 0.1, np.float32))
    ret += r
out += [ret, float(obs.sum())]
print(" ".join(float(v).hex() for v in out))
"""


def attack_determinism(t: Tally, n: int) -> None:
    lo, hi = widened_box(0.2)
    rng = np.random.default_rng(7)
    for i in range(n):
        vector = (lo + rng.random(len(PARAMETER_NAMES)) * (hi - lo)).tolist()
        code = _PROBE.format(vector=repr(vector))
        runs = [subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
                for _ in range(2)]
        outs = [r.stdout.strip() for r in runs]
        ok = all(r.returncode == 0 for r in runs) and outs[0] == outs[1] and outs[0] != ""
        t.record("determinism", ok, f"morphology #{i}: {outs} {runs[0].stderr[-300:]}")


# ---------------------------------------------------------------------------------------------- env abuse
def _rss_mb() -> float:
    with open("/proc/self/status") as f:
        for line in f:
            if line.startswith("VmRSS:"):
                return int(line.split()[1]) / 1024
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024


def attack_env_abuse(t: Tally, n_resets: int) -> None:
    import gymnasium as gym

    env = gym.make("Szabadka3-Flat-v0", measured_cycles=1).unwrapped
    zero = np.zeros(24, np.float32)
    try:
        env.step(zero)
        t.record("env abuse", False, "step before reset was accepted")
    except gym.error.ResetNeeded:
        t.record("env abuse", True, "step before reset")
    env.reset(seed=0)
    done = False
    while not done:
        _, _, term, trunc, info = env.step(zero)
        done = term or trunc
    try:
        env.step(zero)
        t.record("env abuse", False, "step after the episode's end was accepted")
    except gym.error.ResetNeeded:
        t.record("env abuse", True, "step after done")
    # a refused reset leaves the env usable with its previous body
    before = env.morphology
    try:
        env.reset(options={"morphology": {"body_height": -1.0}})
    except ValueError:
        pass
    obs, _ = env.reset(seed=0)
    t.record("env abuse", env.morphology == before and obs.shape == (67,), "reset after a refused morphology")
    # resets with new bodies: a valid, finite episode start each time, and no memory growth
    lo, hi = widened_box(0.3)
    rng = np.random.default_rng(3)
    rss = []
    for i in range(n_resets):
        m = Morphology.from_vector(lo + rng.random(len(PARAMETER_NAMES)) * (hi - lo))
        obs, info = env.reset(seed=i, options={"morphology": m})
        for _ in range(5):
            obs, _, term, trunc, _ = env.step(zero)
            if term or trunc:  # a fuzzed body may fall at once
                break
        rss.append(_rss_mb())
        t.record("env abuse", bool(np.all(np.isfinite(obs))) and env.morphology == m, f"reset with new body #{i}")
    if len(rss) >= 4:
        half = len(rss) // 2
        growth = (rss[-1] - rss[half]) / rss[half]
        t.notes.append(f"RSS over {len(rss)} resets with new bodies: {rss[0]:.0f} MB after the first, "
                       f"{rss[half]:.0f} MB at the middle, {rss[-1]:.0f} MB at the end "
                       f"({100 * growth:+.1f} % over the second half)")
        t.record("env abuse", growth < 0.10, f"RSS {rss[half]:.0f} → {rss[-1]:.0f} MB over the second half of "
                                             f"{len(rss)} resets ({100 * growth:+.1f} %)")
    env.close()
    env.close()  # closing twice is harmless
    t.record("env abuse", True, "close twice")


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="a few fuzzed morphologies and resets (a test runs this)")
    args = ap.parse_args(argv)
    n_fuzz, n_det, n_resets, n_flips = (2, 1, 5, 20) if args.quick else (120, 5, 200, 300)
    t = Tally()
    t0 = time.perf_counter()
    with tempfile.TemporaryDirectory() as d:
        tmp = Path(d)
        attack_api(t)
        attack_env(t)
        attack_cli(t, tmp)
        attack_run_dirs(t, tmp)
        attack_store(t, tmp, n_flips)
    attack_adapters(t)
    attack_fuzz(t, n_fuzz)
    attack_determinism(t, n_det)
    attack_env_abuse(t, n_resets)
    print(f"Reliability attack (application side){' --quick' if args.quick else ''}: "
          f"{time.perf_counter() - t0:.0f} s")
    print(t.table())
    for note in t.notes:
        print(note)
    if t.failures:
        print("\nfailures:")
        for f in t.failures:
            print("  " + f)
    return 1 if t.failures else 0


if __name__ == "__main__":
    sys.exit(main())
