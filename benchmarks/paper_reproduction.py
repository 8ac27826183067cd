"""The paper's results beside ours (Burkus et al. 2022, §5.4–5.5, Tables 7–8, Figs. 8–9).

* **Table 8 analog**: the initial structure, our best optimum (the best run of
  ``optimizer_comparison.py``, or ``--optimum FILE``) and the paper's Table 7 optimum (two-step, 120×40,
  filled from its first step) evaluated in *our* model: every objective in each of the three scenarios and
  the 3-scenario average change of energy, rotation, torque differences and dexterity, beside the paper's
  −22.16 %, −61.83 %, −49.13 %, 0.
* **54-scenario validation** (§5.5): slopes −40…40° × payloads 0…2.5 kg, paired t-tests, Fig. 9-like
  distributions; energy also normalised by the slope with the paper's 39 J/m/deg and with our fitted one.
* **Range** on the 266.4 kJ battery on flat ground (paper: 2881 → 2258 J/m, 92 m → 118 m).

``python benchmarks/paper_reproduction.py`` (full) or ``--quick`` (1 measured cycle, 6 validation scenarios).
Writes ``benchmarks/results/paper_reproduction/`` (CSVs, ``validation.png``, ``report.md``).
"""

from __future__ import annotations

import argparse
import json
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import Morphology, paper_optimum
from hexapod_gym.morphology_io import load_morphology_file
from hexapod_gym.plots import pyplot
from hexapod_gym.scenarios import PAPER_SET, VALIDATION_GRID
from hexapod_gym.validation import PAPER_SLOPE_COEFFICIENT, validate

from provenance import header

HERE = Path(__file__).parent
RESULTS = HERE / "results" / "paper_reproduction"
COMPARISON = HERE / "results" / "optimizer_comparison"
#: The paper's Table 8 (3-scenario average, normalised to the initial structure) and §5.4 figures.
PAPER_TABLE8 = {"energy": -22.16, "rotation": -61.83, "torque": -49.13, "dexterity": 0.0}
PAPER_FLAT_ENERGY = (2881.0, 2258.0)  # J/m before, after
PAPER_RANGE = (92.0, 118.0)  # m
PAPER_FITNESS = {"initial": 12.0, "two_step_second_80x30": 6.65, "two_step_second_120x40": 6.68}


def best_from_comparison(folder: Path) -> tuple[Morphology, str] | None:
    best, where = None, None
    for p in sorted((folder / "runs").glob("*/best.json")):
        d = json.loads(p.read_text())
        if best is None or d["best_fitness"] < best[0]:
            best, where = (d["best_fitness"], d["best_parameters"]), p.parent.name
    if best is None:
        return None
    return Morphology.from_mapping(best[1]), f"best run of optimizer_comparison ({where}, fitness {best[0]:.4f})"


def table8(results: dict) -> pd.DataFrame:
    """Per structure: the 3-scenario average of each objective normalised to the initial structure."""
    init = results["initial"]
    rows = []
    for label, res in results.items():
        row = {"structure": label, "fitness": res.multi_fitness}
        for o in ("energy", "rotation", "torque"):
            ratios = [getattr(res.objectives[s], o) / getattr(init.objectives[s], o) for s in res.objectives]
            row[f"{o}_normalised"] = float(np.mean(ratios))
            row[f"{o}_change_percent"] = 100 * (row[f"{o}_normalised"] - 1)
        row["dexterity"] = float(np.mean([res.objectives[s].dexterity for s in res.objectives]))
        rows.append(row)
    return pd.DataFrame(rows)


def per_scenario(results: dict) -> pd.DataFrame:
    frames = []
    for label, res in results.items():
        df = res.to_frame()
        df.insert(0, "structure", label)
        frames.append(df)
    return pd.concat(frames, ignore_index=True)


def plot_validation(validations: dict, path: Path) -> None:
    """Fig. 9-like histograms over the scenarios that both structures walk (the ones the t-tests use)."""
    plt = pyplot()

    cols = [("energy_norm_paper", f"f_E − {PAPER_SLOPE_COEFFICIENT:g}·slope [J/m] (paper's c)"),
            ("energy_norm_fitted", "f_E − c·slope [J/m] (our fitted c)"), ("energy", "f_E [J/m]"),
            ("torque", "f_τ [N·m]"), ("rotation", "f_r [deg]")]
    fig, axes = plt.subplots(len(validations), len(cols), figsize=(20, 3.8 * len(validations)), dpi=100,
                             squeeze=False)
    for row, (label, v) in enumerate(validations.items()):
        o = v.table[v.table.structure == "original"].reset_index(drop=True)
        c = v.table[v.table.structure == "candidate"].reset_index(drop=True)
        ok = v.compared
        for ax, (col, xlabel) in zip(axes[row], cols):
            bins = np.histogram_bin_edges(np.r_[o[col][ok], c[col][ok]], 16)
            ax.hist(o[col][ok], bins, alpha=0.55, color="tab:blue", label="original")
            ax.hist(c[col][ok], bins, alpha=0.55, color="tab:red", label=label)
            ax.set_xlabel(xlabel)
            ax.set_ylabel("scenarios")
            ax.grid(alpha=0.3)
        axes[row][0].set_title(f"{label}: {int(ok.sum())} of {len(ok)} scenarios walked by both "
                               f"(fitted c = {v.fitted_slope_coefficient:.1f} J/m/deg)", fontsize=9, loc="left")
        axes[row][0].legend(fontsize=8)
    n = len(next(iter(validations.values())).compared)
    fig.suptitle(f"{n}-scenario validation{'' if n == 54 else ' (of the paper’s 54)'}: distributions of the objectives "
                 f"(like the paper's Fig. 9)")
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--optimum", help="a morphology file (JSON/YAML, or a run's summary.json) to use as ours")
    ap.add_argument("--comparison", type=Path, default=COMPARISON, help="optimizer_comparison output folder")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--quick", action="store_true")
    args = ap.parse_args(argv)
    settings = EvaluationSettings(measured_cycles=1) if args.quick else EvaluationSettings()
    grid = VALIDATION_GRID[::9] if args.quick else VALIDATION_GRID
    args.out.mkdir(parents=True, exist_ok=True)
    t0 = time.perf_counter()

    structures = {"initial": Morphology(), "paper_two_step_120x40": paper_optimum("two_step_second_120x40")}
    ours_desc = None
    if args.optimum:
        structures["ours"] = load_morphology_file(args.optimum)
        ours_desc = f"from {args.optimum}"
    else:
        found = best_from_comparison(args.comparison)
        if found:
            structures["ours"], ours_desc = found
    results = {k: evaluate(m, PAPER_SET, settings) for k, m in structures.items()}
    t8 = table8(results)
    scen = per_scenario(results)
    t8.to_csv(args.out / "table8.csv", index=False)
    scen.to_csv(args.out / "objectives_per_scenario.csv", index=False)

    validations = {}
    for label in [k for k in structures if k != "initial"]:
        v = validate(structures[label], scenarios=grid, settings=settings, n_workers=args.workers)
        validations[label] = v
        v.table.to_csv(args.out / f"validation_{label}.csv", index=False)
        v.tests.to_csv(args.out / f"validation_tests_{label}.csv", index=False)
    plot_validation(validations, args.out / "validation.png")

    battery = DEFAULT_CONSTANTS.battery.stored_energy_j
    flat = {k: r.objectives["flat"].energy for k, r in results.items()}
    rng = {k: battery / e for k, e in flat.items()}

    lines = ["# The paper's results and ours", "", header(sys.argv if argv is None else [sys.argv[0], *argv]),
             f"{len(grid)} validation scenarios; measured cycles {settings.measured_cycles or 3}.",
             f"Our optimum: {ours_desc or 'none found (run optimizer_comparison.py first or pass --optimum)'}.", "",
             "## Table 8 analog (3-scenario average, normalised to the initial structure)", "",
             t8.to_markdown(index=False, floatfmt=".4f"), "",
             "Paper (Table 8, its own model): energy −22.16 %, rotation −61.83 %, torque differences −49.13 %, "
             "dexterity 0 → 0; fitness 12 → 6.65 (two-step 80×30) / 6.68 (120×40).", "",
             "## Every objective per scenario", "",
             scen[["structure", "scenario", "energy", "cost_of_transport", "rotation", "torque", "dexterity",
                   "translation", "vibration", "mass", "speed", "fitness"]].to_markdown(index=False, floatfmt=".4g"),
             "",
             "## Flat-ground energy and range on the 266.4 kJ battery", "",
             "| structure | f_E flat [J/m] | range [m] |", "|---|---|---|"]
    for k in structures:
        lines.append(f"| {k} | {flat[k]:.0f} | {rng[k]:.0f} |")
    lines += [f"| paper: initial → optimised | {PAPER_FLAT_ENERGY[0]:.0f} → {PAPER_FLAT_ENERGY[1]:.0f} | "
              f"{PAPER_RANGE[0]:.0f} → {PAPER_RANGE[1]:.0f} |", "",
              f"## {len(grid)}-scenario validation, paired t-tests (candidate against the original structure)", ""]
    for label, v in validations.items():
        lines += [f"### {label}", "", v.tests.to_markdown(index=False, floatfmt=".4g"), "",
                  f"Fitted slope coefficient of the original's energy: {v.fitted_slope_coefficient:.1f} J/m per degree "
                  f"(paper: {PAPER_SLOPE_COEFFICIENT:g}); scenarios excluded from the tests because either "
                  f"structure fell, diverged or made no progress: {v.excluded}.", ""]
    lines += ["![validation](validation.png)", ""]
    text = "\n".join(lines)
    (args.out / "report.md").write_text(text)
    print(text)
    print(f"total {time.perf_counter() - t0:.0f} s; written {args.out}", file=sys.stderr)
    return {"table8": t8, "validations": validations, "range": rng}


if __name__ == "__main__":
    main()
