"""Writes ``benchmarks/reference/best_known.csv`` from the shipped results (``hexapod-gym verify`` checks it).

Rows: the main job's best design (``benchmarks/reference/main-job/summary.json``, its fitness as that run
recorded it) and the initial structure as a baseline on the paper's problem and on the cheap ``pair-flat``
instance (one measured cycle), evaluated here.  ``python benchmarks/best_known.py [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import mujoco

from hexapod_gym import __version__
from hexapod_gym.app.best_known import Claim, evaluate_claim, write_claims
from hexapod_gym.morphology import Morphology

REFERENCE = Path(__file__).resolve().parent / "reference"


def main_job_claim() -> Claim:
    summary = json.loads((REFERENCE / "main-job" / "summary.json").read_text())
    inner = summary["options"]["inner"]
    popsize = summary["options"]["inner_options"]["popsize"]
    how = (f"{summary['optimizer']} (inner {inner}, population {popsize}), seed {summary['seed']}: "
           f"benchmarks/reference/main-job")
    v = summary["versions"]
    return Claim("full19-eq13", "converged", int(summary["n_evaluations"]), float(summary["best_fitness"]), how,
                 f"hexapod-gym {v['hexapod-gym']}; mujoco {v['mujoco']}",
                 {n: float(p["value"]) for n, p in summary["best_parameters"].items()})


def baseline(instance_id: str, fidelity: str) -> Claim:
    design = Morphology().to_dict()
    claim = Claim(instance_id, fidelity, 0, 0.0, "the paper's initial structure (Table 2), no search",
                  f"hexapod-gym {__version__}; mujoco {mujoco.__version__}", design)
    fitness, reason = evaluate_claim(claim)
    assert not reason, reason
    return Claim(**{**vars(claim), "fitness": fitness})


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--out", type=Path, default=REFERENCE / "best_known.csv")
    args = ap.parse_args()
    claims = [main_job_claim(), baseline("full19-eq13", "converged"), baseline("pair-flat", "measured_cycles=1")]
    write_claims(args.out, claims)
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
