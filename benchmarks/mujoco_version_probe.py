"""One line of JSON about the MuJoCo and the package this interpreter imports: MuJoCo's version, the raw
``mj_step`` rate, the time of one 3-scenario evaluation of the initial and the paper's final structure (and their
fitness to the last bit), and of one zero-action episode of ``Szabadka3-Uphill30-v0`` (the env's step loop).

``--compare PY_A PY_B --out DIR`` runs the probe with two interpreters in turn, A, B, B, A per repeat (each with this
checkout first on its path), so that two MuJoCo versions are compared paired, on the same model, and writes
``probe.jsonl`` and ``report.md`` (medians per side, the paired speed ratios, whether the fitness bits agree)::

    python benchmarks/mujoco_version_probe.py --compare .venv-401/bin/python .venv-420/bin/python --out DIR

``--checkouts DIR_A DIR_B`` compares two checkouts of the package instead, on this interpreter (each checkout first
on the path): a change of the code measured paired, on the same MuJoCo::

    python benchmarks/mujoco_version_probe.py --checkouts OLD_CHECKOUT NEW_CHECKOUT --repeats 4 --out DIR
"""

from __future__ import annotations

import argparse
import json
import statistics
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def probe() -> dict:
    import gymnasium as gym
    import mujoco
    import numpy as np

    import hexapod_gym
    from hexapod_gym.evaluate import evaluate
    from hexapod_gym.morphology import Morphology, paper_optimum

    from provenance import commit_of, raw_step_rate, shown_path

    package = Path(hexapod_gym.__file__).parent.parent
    out = {"mujoco": mujoco.__version__, "package": f"{shown_path(str(package))} ({commit_of(package)})",
           "raw_steps_per_s": raw_step_rate()}
    for label, m in (("initial", Morphology()), ("final", paper_optimum())):
        evaluate(m)  # the normalisation and warm-up
        t = time.perf_counter()
        r = evaluate(m)
        out[f"{label}_eval_s"] = time.perf_counter() - t
        out[f"{label}_fitness"] = r.multi_fitness.hex()
    env = gym.make("Szabadka3-Uphill30-v0")
    zero = np.zeros(env.action_space.shape, np.float32)
    for _ in range(2):  # the first is the warm-up
        env.reset(seed=0)
        t, done, total = time.perf_counter(), False, 0.0
        while not done:
            _, reward, term, trunc, _ = env.step(zero)
            total += reward
            done = term or trunc
        out["env_episode_s"] = time.perf_counter() - t
    out["env_return"] = total.hex()
    env.close()
    return out


def _bits(hexfloat: str) -> str:
    return f"{float.fromhex(hexfloat)!r} ({hexfloat})"


def compare(side_a: tuple[str, Path], side_b: tuple[str, Path], repeats: int, out: Path, *,
            by: str = "mujoco") -> list[dict]:
    """Probe the sides (interpreter, checkout) A, B, B, A per repeat; ``by``: what tells the sides apart in the
    report (``"mujoco"``: the version, ``"package"``: the checkout)."""
    sys.path.insert(0, str(HERE))
    from provenance import checkout_run

    rows = []
    for r in range(repeats):
        for py, checkout in (side_a, side_b, side_b, side_a):
            stdout, _ = checkout_run(checkout, [str(Path(__file__).resolve())], python=py)
            rows.append({"repeat": r, "python": py, **json.loads(stdout.strip().splitlines()[-1])})
    out.mkdir(parents=True, exist_ok=True)
    (out / "probe.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    versions = list(dict.fromkeys(row[by] for row in rows))
    a, b = versions[0], versions[-1]  # the same when both sides are one (a test of the probe itself)
    what = "MuJoCo" if by == "mujoco" else "checkout"

    def median(version, key):
        return statistics.median(row[key] for row in rows if row[by] == version)

    keys = ("raw_steps_per_s", "initial_eval_s", "final_eval_s", "env_episode_s")
    keys = tuple(k for k in keys if all(k in row for row in rows))
    ratios = {key: [] for key in keys}
    for i in range(0, len(rows), 4):  # A B B A: B's mean over A's mean, per repeat
        block = rows[i:i + 4]
        for key in ratios:
            ra = (block[0][key] + block[3][key]) / 2
            rb = (block[1][key] + block[2][key]) / 2
            ratios[key].append(rb / ra if key == "raw_steps_per_s" else ra / rb)  # > 1: B faster
    bits = {"initial": "initial_fitness", "final": "final_fitness", "env return": "env_return"}
    bits = {label: key for label, key in bits.items() if all(key in row for row in rows)}
    same = {label: len({row[key] for row in rows}) == 1 for label, key in bits.items()}
    sys.path.insert(0, str(HERE))
    from provenance import header

    title = (f"# MuJoCo {a} against {b}, paired on the same model" if by == "mujoco" else
             f"# Two checkouts, paired on MuJoCo {rows[0]['mujoco']}")
    lines = [title, "", header(), "",
             f"{repeats} repeats of A, B, B, A (A: {what} {a}, B: {what} {b}); each probe: the raw `mj_step` rate, "
             "one 3-scenario evaluation (Eq. 13) of the initial and of the paper's final structure"
             + (", one zero-action episode of `Szabadka3-Uphill30-v0`" if "env_episode_s" in keys else "") + ".", "",
             "| measure | A (median) | B (median) | B speed / A speed, per repeat |",
             "|---|---|---|---|"]
    for key in keys:
        unit = "steps/s" if key == "raw_steps_per_s" else "s"
        lines.append(f"| {key} [{unit}] | {median(a, key):.4g} | {median(b, key):.4g} | "
                     f"{', '.join(f'{x:.3f}' for x in ratios[key])} |")
    lines += ["", "Result bits: " + "; ".join(
        f"{label} " + ("identical on both" if same[label] else "differ: " + ", ".join(
            f"{v} {_bits(next(row[key] for row in rows if row[by] == v))}" for v in versions))
        for label, key in bits.items()), ""]
    (out / "report.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--compare", nargs=2, metavar=("PYTHON_A", "PYTHON_B"))
    ap.add_argument("--checkouts", nargs=2, type=Path, metavar=("DIR_A", "DIR_B"))
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "mujoco_versions")
    args = ap.parse_args(argv)
    if args.compare and args.checkouts:
        ap.error("--compare and --checkouts are two kinds of comparison: give one")
    if args.compare:
        compare((args.compare[0], HERE.parent), (args.compare[1], HERE.parent), args.repeats, args.out)
    elif args.checkouts:
        a, b = (p.resolve() for p in args.checkouts)
        compare((sys.executable, a), (sys.executable, b), args.repeats, args.out, by="package")
    else:
        print(json.dumps(probe()))


if __name__ == "__main__":
    main()
