"""Do the designs the project reports follow their gait?  The paper's premises for every reported design.

The paper's robot walks "at the highest speed at which [it] can follow the trajectory of the foot without any error"
(§4.4), on non-slip feet.  A reported optimum must do the same on every optimisation scenario: no drive at its
voltage limit for more than 5 % of the window (the drives deform the trajectory there), the feet off the ground for at
least 90 % of the planned swing (a foot that drags does not follow its trajectory), and the RMS foot-position error
of the actual joint angles against the commanded ones (``diagnostics.foot_tracking_error``).

Designs: the main job's optimum (``--summary``, repeatable), every point of a Pareto front (``--front``), the best
run of each optimiser of a comparison (``--comparison``: its ``runs/*/best.json``), and the paper's initial and final
structures for reference.  ``python benchmarks/premises.py`` (the shipped files) or ``--quick`` (one measured cycle,
the first 3 front points).  Writes ``premises.csv`` and ``report.md`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import pandas as pd

from hexapod_gym.diagnostics import (
    MAX_SATURATED,
    MIN_LIFTOFF,
    foot_tracking_error,
    liftoff_fraction,
    saturated_fraction,
)
from hexapod_gym.morphology import PARAMETERS, Morphology, paper_optimum
from hexapod_gym.morphology_io import load_morphology_file
from hexapod_gym.scenarios import PAPER_SET
from hexapod_gym.simulation import simulate

from provenance import header

HERE = Path(__file__).parent
REFERENCE = HERE / "reference"


def _name(path: Path) -> str:
    """A path as the report names it: relative to the repository where it lies inside it."""
    try:
        return str(Path(path).resolve().relative_to(HERE.parent))
    except ValueError:
        return str(path)


def designs(args) -> list[tuple[str, Morphology]]:
    out = [("initial structure", Morphology()), ("paper's final structure", paper_optimum())]
    for path in args.summary:
        out.append((f"optimum of {_name(path)}", load_morphology_file(path)))
    for path in args.front:
        front = pd.read_csv(path)
        names = [p.name for p in PARAMETERS]
        rows = front.head(3) if args.quick else front
        for i, row in rows.iterrows():
            out.append((f"{_name(path)} point {i}", Morphology(**{n: float(row[n]) for n in names})))
    for folder in args.comparison:
        for best in sorted(Path(folder).glob("runs/*/best.json")):
            out.append((f"best of {best.parent.name}", Morphology.from_mapping(json.loads(best.read_text())
                                                                               ["best_parameters"])))
    return out


def premises(m: Morphology, measured_cycles: int | None) -> dict:
    row = {}
    for ws in PAPER_SET:
        tr = simulate(m, ws.scenario, measured_cycles=measured_cycles)
        row[f"{ws.name}.saturated"] = saturated_fraction(tr)
        row[f"{ws.name}.liftoff"] = liftoff_fraction(tr)
        row[f"{ws.name}.foot_error_mm"] = 1e3 * foot_tracking_error(tr)
    row["max_saturated"] = max(row[f"{w.name}.saturated"] for w in PAPER_SET)
    row["min_liftoff"] = min(row[f"{w.name}.liftoff"] for w in PAPER_SET)
    row["holds"] = bool(row["max_saturated"] <= MAX_SATURATED and row["min_liftoff"] >= MIN_LIFTOFF)
    return row


def main(argv=None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--summary", type=Path, nargs="*", default=[REFERENCE / "main-job" / "summary.json"])
    ap.add_argument("--front", type=Path, nargs="*", default=[REFERENCE / "pareto" / "front.csv"])
    ap.add_argument("--comparison", type=Path, nargs="*", default=[])
    ap.add_argument("--quick", action="store_true")
    ap.add_argument("--out", type=Path, default=HERE / "results" / "premises")
    args = ap.parse_args(argv)
    cycles = 1 if args.quick else None
    rows = [dict(design=label, **premises(m, cycles)) for label, m in designs(args)]
    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "premises.csv", index=False)
    cols = ["design", "max_saturated", "min_liftoff"] + [f"{w.name}.foot_error_mm" for w in PAPER_SET] + ["holds"]
    text = ("# The premises of the reported designs\n\n" + header(sys.argv if argv is None else [sys.argv[0], *argv])
            + f"- rule: a drive at its voltage limit ≤ {MAX_SATURATED:.0%} of every optimisation scenario's window, "
            f"feet off the ground ≥ {MIN_LIFTOFF:.0%} of the planned swing\n\n"
            f"{int(table.holds.sum())} of {len(table)} designs hold the premises.\n\n"
            + table[cols].to_markdown(index=False, floatfmt=".3f") + "\n")
    (args.out / "report.md").write_text(text)
    print(text)
    return table


if __name__ == "__main__":
    main()
