"""Writes ``benchmarks/reference/best_known.csv`` from the shipped results (``hexapod-gym verify`` checks it).

Rows: the main job's best design (``benchmarks/reference/main-job/summary.json``, its fitness as that run
recorded it), with ``--comparison DIR`` the best design over every run of an optimiser comparison (``DIR/runs/*/``:
each run's ``best.json`` and its store's optimiser, options, seed and budget), and the initial structure as a
baseline on the paper's problem and on the cheap ``pair-flat`` instance (one measured cycle), evaluated here.
``python benchmarks/best_known.py [--comparison DIR] [--out FILE]``.
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path

import mujoco

from hexapod_gym import __version__
from hexapod_gym.app.best_known import Claim, evaluate_claim, write_claims
from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.morphology import Morphology
from optimizers.store import RunStore, normalise

REFERENCE = Path(__file__).resolve().parent / "reference"


def _population(options: dict) -> str:
    """A run's population as the rows name it: ``population N``, or ``inner NAME, population N``."""
    if "inner" in options:
        return f"inner {options['inner']}, population {options.get('inner_options', {}).get('popsize')}"
    return f"population {options.get('popsize')}"


def main_job_claim() -> Claim:
    summary = json.loads((REFERENCE / "main-job" / "summary.json").read_text())
    how = (f"{summary['optimizer']} ({_population(summary['options'])}), seed {summary['seed']}: "
           f"benchmarks/reference/main-job")
    v = summary["versions"]
    return Claim("full19-eq13", "converged", int(summary["n_evaluations"]), float(summary["best_fitness"]), how,
                 f"hexapod-gym {v['hexapod-gym']}; mujoco {v['mujoco']}",
                 {n: float(p["value"]) for n, p in summary["best_parameters"].items()})


def comparison_claim(folder: Path) -> Claim:
    """The best design over the comparison's runs in ``folder`` (the first run in name order on a tie), with the
    fitness its run recorded, evaluated here to confirm it (the row's versions are this evaluation's)."""
    bests = sorted(Path(folder).glob("runs/*/best.json"))
    if not bests:
        raise SystemExit(f"best_known.py: --comparison {folder} holds no runs/*/best.json (a finished comparison's "
                         "output folder)")
    path = min(bests, key=lambda b: json.loads(b.read_text())["best_fitness"])
    best = json.loads(path.read_text())
    with RunStore.open(path.parent / "store.sqlite") as store:
        meta = store.meta
    if meta["problem"] != normalise(HexapodProblem().describe()):
        raise SystemExit(f"best_known.py: the comparison in {folder} was not run on HexapodProblem() (instance "
                         "full19-eq13 at the converged level): its designs are not claims on that instance")
    how = (f"{meta['optimizer']} ({_population(meta['options'])}), seed {meta['seed']}, the best run of the "
           f"optimiser comparison: benchmarks/reference/optimizer_comparison")
    claim = Claim("full19-eq13", "converged", int(meta["budget"]), float(best["best_fitness"]), how,
                  f"hexapod-gym {__version__}; mujoco {mujoco.__version__}", dict(best["best_parameters"]))
    fitness, reason = evaluate_claim(claim)
    if reason or fitness != claim.fitness:
        raise SystemExit(f"best_known.py: {path} claims {claim.fitness!r}; evaluated here: {fitness!r} {reason}")
    return claim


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
    ap.add_argument("--comparison", type=Path, metavar="DIR",
                    help="an optimiser comparison's output folder (benchmarks/results/optimizer_comparison)")
    args = ap.parse_args()
    found = [comparison_claim(args.comparison)] if args.comparison is not None else []
    claims = [main_job_claim(), *found, baseline("full19-eq13", "converged"),
              baseline("pair-flat", "measured_cycles=1")]
    write_claims(args.out, claims)
    print(f"written: {args.out}")


if __name__ == "__main__":
    main()
