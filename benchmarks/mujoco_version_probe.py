"""One line of JSON about the MuJoCo this interpreter imports: its version, the raw ``mj_step`` rate, the time of
one 3-scenario evaluation of the initial and the paper's final structure, and their fitness to the last bit.

``--compare PY_A PY_B --out DIR`` runs the probe with two interpreters in turn, A, B, B, A per repeat (each with this
checkout first on its path), so that two MuJoCo versions are compared paired, on the same model, and writes
``probe.jsonl`` and ``report.md`` (medians per version, the paired speed ratios, whether the fitness bits agree)::

    python benchmarks/mujoco_version_probe.py --compare .venv-401/bin/python .venv-420/bin/python --out DIR
"""

from __future__ import annotations

import argparse
import json
import os
import statistics
import subprocess
import sys
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent


def probe() -> dict:
    import mujoco

    from hexapod_gym.evaluate import evaluate
    from hexapod_gym.morphology import Morphology, paper_optimum

    from provenance import raw_step_rate

    out = {"mujoco": mujoco.__version__, "raw_steps_per_s": raw_step_rate()}
    for label, m in (("initial", Morphology()), ("final", paper_optimum())):
        evaluate(m)  # the normalisation and warm-up
        t = time.perf_counter()
        r = evaluate(m)
        out[f"{label}_eval_s"] = time.perf_counter() - t
        out[f"{label}_fitness"] = r.multi_fitness.hex()
    return out


def compare(python_a: str, python_b: str, repeats: int, out: Path) -> list[dict]:
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(HERE.parent), str(HERE)])}
    rows = []
    for r in range(repeats):
        for py in (python_a, python_b, python_b, python_a):
            done = subprocess.run([py, str(Path(__file__).resolve())], env=env, capture_output=True, text=True,
                                  check=True)
            rows.append({"repeat": r, "python": py, **json.loads(done.stdout.strip().splitlines()[-1])})
    out.mkdir(parents=True, exist_ok=True)
    (out / "probe.jsonl").write_text("".join(json.dumps(row) + "\n" for row in rows))
    versions = list(dict.fromkeys(row["mujoco"] for row in rows))
    a, b = versions[0], versions[-1]

    def median(version, key):
        return statistics.median(row[key] for row in rows if row["mujoco"] == version)

    ratios = {key: [] for key in ("raw_steps_per_s", "initial_eval_s", "final_eval_s")}
    for i in range(0, len(rows), 4):  # A B B A: B's mean over A's mean, per repeat
        block = rows[i:i + 4]
        for key in ratios:
            ra = (block[0][key] + block[3][key]) / 2
            rb = (block[1][key] + block[2][key]) / 2
            ratios[key].append(rb / ra if key == "raw_steps_per_s" else ra / rb)  # > 1: B faster
    same = {label: len({row[f"{label}_fitness"] for row in rows}) == 1 for label in ("initial", "final")}
    sys.path.insert(0, str(HERE))
    from provenance import header

    lines = [f"# MuJoCo {a} against {b}, paired on the same model", "", header(), "",
             f"{repeats} repeats of A, B, B, A (A: MuJoCo {a}, B: MuJoCo {b}); each probe: the raw `mj_step` rate and "
             "one 3-scenario evaluation (Eq. 13) of the initial and of the paper's final structure.", "",
             "| measure | " + f"MuJoCo {a} (median) | MuJoCo {b} (median) | {b} speed / {a} speed, per repeat |",
             "|---|---|---|---|"]
    for key, unit in (("raw_steps_per_s", "steps/s"), ("initial_eval_s", "s"), ("final_eval_s", "s")):
        lines.append(f"| {key} [{unit}] | {median(a, key):.4g} | {median(b, key):.4g} | "
                     f"{', '.join(f'{x:.3f}' for x in ratios[key])} |")
    lines += ["", "Fitness bits: " + "; ".join(
        f"{label} " + ("identical on both" if same[label] else "differ: " + ", ".join(
            f"{v} {next(row[f'{label}_fitness'] for row in rows if row['mujoco'] == v)}" for v in versions))
        for label in ("initial", "final")), ""]
    (out / "report.md").write_text("\n".join(lines))
    print("\n".join(lines))
    return rows


def main(argv: list[str] | None = None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    ap.add_argument("--compare", nargs=2, metavar=("PYTHON_A", "PYTHON_B"))
    ap.add_argument("--repeats", type=int, default=2)
    ap.add_argument("--out", type=Path, default=HERE / "results" / "mujoco_versions")
    args = ap.parse_args(argv)
    if args.compare:
        compare(*args.compare, args.repeats, args.out)
    else:
        print(json.dumps(probe()))


if __name__ == "__main__":
    main()
