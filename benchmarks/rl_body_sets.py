"""The fixed train (100) and test (20) body sets of morphology-conditioned RL, with their walk flags.

Each set is drawn uniformly over the paper's search box from its own seed (``hexapod_gym.envs.bodies.BODY_SETS``),
then every body walks one episode of ``Szabadka3-Flat-v0`` with the built-in gait and one measured cycle
(``hexapod_gym.envs.bodies.walk_record``): ``walks`` is false for a body that fell, diverged, made no progress,
commanded a foot out of reach or held a drive at its voltage limit for more than 5 % of the window.  Writes
``hexapod_gym/data/rl_bodies_{train,test}.csv`` (shipped with the package; ``body_set("train")`` reads it).

    python benchmarks/rl_body_sets.py            # both sets, about two minutes of one core
    python benchmarks/rl_body_sets.py --quick --out /tmp/bodies   # three bodies per set
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

from hexapod_gym.envs.bodies import BODY_SETS, draw_body_set, walk_record
from hexapod_gym.morphology import PARAMETER_NAMES

DATA = Path(__file__).resolve().parents[1] / "hexapod_gym" / "data"
COLUMNS = ("body", *PARAMETER_NAMES, "walks", "flat_return", "flags", "saturated_fraction")


def main(argv=None) -> dict[str, Path]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=DATA, help="directory of the two CSV files")
    ap.add_argument("--quick", action="store_true", help="the first three bodies of each set")
    args = ap.parse_args(argv)
    args.out.mkdir(parents=True, exist_ok=True)
    written = {}
    for name in BODY_SETS:
        bodies = draw_body_set(name)[:3] if args.quick else draw_body_set(name)
        path = written[name] = args.out / f"rl_bodies_{name}.csv"
        with path.open("w", newline="") as f:
            w = csv.writer(f, lineterminator="\n")
            w.writerow(COLUMNS)
            for i, body in enumerate(bodies):
                rec = walk_record(body)
                w.writerow([i, *(repr(v) for v in body.to_vector().tolist()), rec["walks"],
                            f"{rec['flat_return']:.6f}", rec["flags"], f"{rec['saturated_fraction']:.4f}"])
        walking = sum(r["walks"] == "True" for r in csv.DictReader(path.read_text().splitlines()))
        print(f"{name}: {len(bodies)} bodies, {walking} walk with the built-in gait; written {path}")
    return written


if __name__ == "__main__":
    main()
