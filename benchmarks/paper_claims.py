"""Every quantitative claim of the paper (Burkus et al., Machines 2022) against our model, in one table.

Each row: the claim, where the paper makes it, the paper's value, ours, whether they agree, and — where they do not —
the cause as far as the model's own traces locate it.  The structures are the paper's: the initial structure and its
six Table 7 results (``paper_optimum``; "final" is the two-step second step, 120 × 40), evaluated with the package's
defaults.  ``--optimum FILE`` adds our own optimum's premises (a run's ``summary.json``).

``python benchmarks/paper_claims.py`` (full: 3 measured cycles, the 54 validation scenarios) or ``--quick`` (one
measured cycle, 6 validation scenarios: the smoke test).  Writes ``claims.csv`` and ``report.md`` to ``--out``.
"""

from __future__ import annotations

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import pandas as pd
from paper_conventions import FINAL, TABLE7
from paper_reproduction import PAPER_FLAT_ENERGY, PAPER_RANGE, PAPER_TABLE8, table8
from scipy.stats import spearmanr

from hexapod_gym import electromechanics as em
from hexapod_gym.constants import DEFAULT_CONSTANTS as C, GRAVITY
from hexapod_gym.diagnostics import MAX_SATURATED, MIN_LIFTOFF, liftoff_fraction, saturated_fraction
from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.model import UNIT_KINDS
from hexapod_gym.morphology import PARAMETERS, Morphology, paper_optimum
from hexapod_gym.morphology_io import load_morphology_file
from hexapod_gym.scenario import Scenario
from hexapod_gym.scenarios import PAPER_SET, VALIDATION_GRID
from hexapod_gym.simulation import simulate
from hexapod_gym.validation import PAPER_SLOPE_COEFFICIENT, validate

from provenance import header

HERE = Path(__file__).parent
OUT = HERE / "results" / "paper_claims"
#: Paper Table 1: the joints' continuous and intermittent torque [N·m]; joints 1–2 (swing, lift) and 3 (knee).
PAPER_RATINGS = {"swing": (1.5, 2.25), "lift": (1.5, 2.25), "knee": (1.0, 1.5)}
#: §2: the battery's continuous current [A], "significantly higher than the sum of the peak currents of the motors".
PAPER_BATTERY_CURRENT = 150.0
#: §5.5: the p-value bound of every objective's paired t-test over the 54 scenarios.
PAPER_P = 1e-12
#: §5.5, Fig. 8: the independent scenarios, every objective improved.
INDEPENDENT = ("uphill15", "downhill15", "payload0.5kg", "payload1.0kg")
def paper_step1() -> tuple[str, ...]:
    """The parameters the paper's first step optimised: the rows its first-step columns fill."""
    table = pd.read_csv(Path(__import__("hexapod_gym").__file__).parent / "data" / "paper_table7.csv")
    names = {p.name for p in PARAMETERS}
    return tuple(n for n in table.loc[table["two_step_first_120x40"].notna(), "name"] if n in names)


def _row(claim, section, paper, ours, agrees, cause=""):
    return dict(claim=claim, section=section, paper=paper, ours=ours, agrees="yes" if agrees is True else
                ("no" if agrees is False else agrees), cause=cause)


def joint_loads(trace) -> dict:
    """Per joint kind (swing, lift, knee): the largest RMS over the window of the six legs' joint torques, and the
    largest |torque| at any physics step of the window [N·m]."""
    w = trace.window
    tau = em.joint_torque(em.unit_torque(trace.actuator_force[w], C), C).reshape(-1, 6, 4)
    rms = np.sqrt(np.mean(tau**2, axis=0))  # (6 legs, 4 joints)
    peak = np.abs(tau).max(axis=0)
    return {kind: (float(rms[:, j].max()), float(peak[:, j].max())) for j, kind in ((1, "swing"), (2, "lift"),
                                                                                  (3, "knee"))}


def current_by_kind(trace) -> dict:
    """Mean battery current drawn by each kind of motor unit over the window [A] (linear drivers: Σ|i|)."""
    i = np.abs(trace.motor_current[trace.window]).reshape(-1, 6, 4).sum(axis=1).mean(axis=0)
    return {kind: float(i[j]) for j, kind in enumerate(UNIT_KINDS)}


def main(argv=None) -> pd.DataFrame:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="one measured cycle, 6 validation scenarios (smoke test)")
    ap.add_argument("--workers", type=int, default=2)
    ap.add_argument("--optimum", help="our optimum (a morphology file or a run's summary.json): its premises")
    ap.add_argument("--main-job", type=Path, default=HERE / "reference" / "main-job" / "summary.json",
                    help="the main job's summary.json: its CR groups against the paper's")
    ap.add_argument("--out", type=Path, default=OUT)
    args = ap.parse_args(argv)
    cycles = 1 if args.quick else None
    settings = EvaluationSettings(measured_cycles=cycles)
    grid = VALIDATION_GRID[::9] if args.quick else VALIDATION_GRID
    initial, final = Morphology(), paper_optimum(FINAL)
    rows = []

    # ---- Table 7 and the two steps
    res = {c: evaluate(paper_optimum(c), PAPER_SET, settings) for c in TABLE7}
    init = evaluate(initial, PAPER_SET, settings)
    ours = {c: r.multi_fitness for c, r in res.items()}
    for c, f in TABLE7.items():
        gap = abs(ours[c] - f)
        rows.append(_row(f"Table 7 fitness, {c.replace('_', ' ')}", "§5.4, Table 7", f"{f:.2f}", f"{ours[c]:.2f}",
                         True if gap <= 0.5 else ("roughly" if gap <= 1.0 else False),
                         "" if gap <= 0.5 else "the model's absolute level (see the conventions study)"))
    rho = spearmanr(list(ours.values()), list(TABLE7.values())).statistic
    rows.append(_row("Table 7 ranking: Spearman ρ of ours against the paper's six", "§5.4, Table 7", "1",
                     f"{rho:+.2f}", bool(rho >= 0.6), ""))
    first = np.mean([ours[c] for c in TABLE7 if "first" in c])
    second = np.mean([ours[c] for c in TABLE7 if "second" in c])
    paper_gap = np.mean([TABLE7[c] for c in TABLE7 if "second" in c]) - np.mean([TABLE7[c] for c in TABLE7
                                                                                  if "first" in c])
    rows.append(_row("the second step improves on the first (mean second − mean first)", "§5.4",
                     f"{paper_gap:+.2f}", f"{second - first:+.2f}", bool(second < first)))
    all_runs = np.mean([ours[c] for c in TABLE7 if c.startswith("all")])
    rows.append(_row("the first step already about as good as the 19-parameter runs (mean first − mean all)",
                     "§5.4", f"{np.mean([7.18, 7.23]) - np.mean([7.34, 7.04]):+.2f}", f"{first - all_runs:+.2f}",
                     bool(abs(first - all_runs) <= 0.5)))

    # ---- Table 8
    t8 = table8({"initial": init, "final": res[FINAL]}).set_index("structure").loc["final"]
    for o in ("energy", "rotation", "torque"):
        ch = t8[f"{o}_change_percent"]
        rows.append(_row(f"Table 8: {o} change, 3-scenario average", "§5.4, Table 8", f"{PAPER_TABLE8[o]:+.2f} %",
                         f"{ch:+.1f} %", bool(ch < 0 and abs(ch - PAPER_TABLE8[o]) <= 15) or
                         ("same sign" if ch < 0 else False)))
    rows.append(_row("Table 8: dexterity before → after", "§5.4, Table 8", "0 → 0",
                     f"{np.mean([init.objectives[w.name].dexterity for w in PAPER_SET]):.3g} → {t8['dexterity']:.3g}",
                     bool(t8["dexterity"] == 0)))

    # ---- flat energy and range
    e0, e1 = init.objectives["flat"].energy, res[FINAL].objectives["flat"].energy
    battery = C.battery.stored_energy_j
    rows.append(_row("flat-ground energy, initial → final [J/m]", "§5.4", f"{PAPER_FLAT_ENERGY[0]:.0f} → "
                     f"{PAPER_FLAT_ENERGY[1]:.0f}", f"{e0:.0f} → {e1:.0f}", bool(abs(e0 / PAPER_FLAT_ENERGY[0] - 1)
                                                                                 <= 0.2),
                     "the energy level: the paper's motor, driver and mass data are not given; the assumed "
                     "linear drivers and 5.75 kg give this level (the conventions study's fE0)"))
    paper_ratio = PAPER_FLAT_ENERGY[1] / PAPER_FLAT_ENERGY[0]
    rows.append(_row("flat-ground energy ratio final / initial", "§5.4", f"{paper_ratio:.3f}", f"{e1 / e0:.3f}",
                     bool(abs(e1 / e0 - paper_ratio) <= 0.05)))
    rows.append(_row("range on the 266.4 kJ battery, initial → final [m]", "§5.4",
                     f"{PAPER_RANGE[0]:.0f} → {PAPER_RANGE[1]:.0f}", f"{battery / e0:.0f} → {battery / e1:.0f}",
                     bool(abs(battery / e0 / PAPER_RANGE[0] - 1) <= 0.2), "follows from the energy level"))

    # ---- 54-scenario validation
    v = validate(final, scenarios=grid, settings=settings, n_workers=args.workers)
    tests = v.tests.set_index("objective")
    for o in ("energy", "rotation", "torque"):
        t = tests.loc[o]
        rows.append(_row(f"{len(grid)}-scenario paired t-test: {o}", "§5.5, Fig. 9", f"improves, p < {PAPER_P:g}",
                         f"{t.change_percent:+.1f} %, p = {t.p:.2g}, n = {int(t.n)}",
                         bool(t.change_percent < 0 and t.p < PAPER_P) or
                         ("improves, p ≥ 1e-12" if t.change_percent < 0 and t.p < 1e-6 else False)))
    o = v.table[v.table.structure == "original"]
    walked = ~(o.fell | o.diverged | o.no_progress)
    flat0 = walked & (o.payload_kg == 0)
    c_grid = v.fitted_slope_coefficient
    c_flat = np.polyfit(o.slope_deg[flat0], o.energy[flat0], 1)[0] if flat0.sum() >= 2 else float("nan")
    traces = {s: simulate(initial, Scenario(slope_deg=s), measured_cycles=cycles) for s in (-30.0, 0.0, 30.0)}
    split = {s: current_by_kind(tr) for s, tr in traces.items()}
    ideal = init.objectives["flat"].mass * GRAVITY * np.pi / 180  # d(m·g·sin θ)/dθ at θ = 0, per metre
    split_text = "; ".join(f"{s:+.0f}°: " + ", ".join(f"{k} {split[s][k]:.2f} A" for k in UNIT_KINDS)
                           for s in (-30.0, 0.0, 30.0))
    rows.append(_row("energy slope coefficient c in f_E − c·slope [J/m per degree]", "§5.5",
                     f"{PAPER_SLOPE_COEFFICIENT:g}", f"{c_grid:.1f} ({len(grid)} scenarios); {c_flat:.1f} (payload 0)",
                     bool(abs(c_grid / PAPER_SLOPE_COEFFICIENT - 1) <= 0.3),
                     f"the battery current by motor kind (initial structure), {split_text}: uphill the knees and "
                     "body modules carry the slope while a differential draws |i_A| + |i_B| ∝ max(|τ_swing|, "
                     "|τ_lift|), which the slope hardly changes; downhill the linear drivers draw |i| for braking "
                     f"as for driving, so energy barely falls. The work against gravity alone is {ideal:.2f} J/m "
                     "per degree; the paper's c is far above it, and no source for its slope dependence was found"))

    # ---- independent scenarios
    before, after = evaluate(initial, INDEPENDENT, settings), evaluate(final, INDEPENDENT, settings)
    change = {k: {ob: 100 * (getattr(after.objectives[k], ob) / getattr(before.objectives[k], ob) - 1)
                  for ob in ("energy", "rotation", "torque")} for k in INDEPENDENT}
    for k, ch in change.items():
        rows.append(_row(f"{k}: every objective improves", "§5.5, Fig. 8", "yes",
                         ", ".join(f"{ob} {v:+.1f} %" for ob, v in ch.items()), all(v < 0 for v in ch.values())))
    rows.append(_row("energy improves more downhill (15°) than uphill", "§5.5", "yes",
                     f"downhill {change['downhill15']['energy']:+.1f} %, uphill {change['uphill15']['energy']:+.1f} %",
                     bool(change["downhill15"]["energy"] < change["uphill15"]["energy"]),
                     "the energy's slope dependence (see the slope coefficient)"))
    rows.append(_row("torque differences improve more uphill (15°) than downhill", "§5.5", "yes",
                     f"uphill {change['uphill15']['torque']:+.1f} %, downhill {change['downhill15']['torque']:+.1f} %",
                     bool(change["uphill15"]["torque"] < change["downhill15"]["torque"])))
    rot = [ch["rotation"] for ch in change.values()]
    rows.append(_row("rotation improves similarly in every case", "§5.5", "yes",
                     f"{min(rot):+.1f} … {max(rot):+.1f} %", bool(max(rot) - min(rot) <= 15)))

    # ---- Table 1 ratings and the battery current
    loads = {(label, s): joint_loads(simulate(m, Scenario(slope_deg=s), measured_cycles=cycles))
             for label, m in (("initial", initial), ("final", final)) for s in (0.0, 30.0, -30.0)}
    for kind, (cont, inter) in PAPER_RATINGS.items():
        for label in ("initial", "final"):
            worst_rms = max(loads[(label, s)][kind][0] for s in (0.0, 30.0, -30.0))
            worst_peak = max(loads[(label, s)][kind][1] for s in (0.0, 30.0, -30.0))
            where = max((0.0, 30.0, -30.0), key=lambda s, k=kind, lb=label: loads[(lb, s)][k][0])
            ok = worst_rms <= cont and worst_peak <= inter
            rows.append(_row(f"{kind} joint of the {label} structure within its rating (RMS ≤ continuous, "
                             "peak ≤ intermittent)", "Table 1; §5.4", f"≤ {cont:g} / ≤ {inter:g} N·m",
                             f"RMS {worst_rms:.2f} ({where:+.0f}°), peak {worst_peak:.2f} N·m", ok,
                             "" if ok else "the loads scale with the assumed masses (5.75 kg in all; the paper "
                             "gives only the 2 kg electronics and the 550 g battery) and the drive gains"))
    peak_current = max(float(em.battery_current(tr.motor_current, None, C).max()) for tr in traces.values())
    rows.append(_row("battery current far below the battery's 150 A (initial structure, flat and ±30°)", "§2",
                     f"≪ {PAPER_BATTERY_CURRENT:g} A", f"peak {peak_current:.1f} A (10 ms mean)",
                     bool(peak_current < PAPER_BATTERY_CURRENT / 5)))

    # ---- CR groups
    if args.main_job.exists():
        report = json.loads(args.main_job.read_text()).get("optimizer_report") or {}
        step1 = set(report.get("groups", {}).get("step1", ()))
        paper = set(paper_step1())
        if step1:
            shared = step1 & paper
            rows.append(_row("CR grouping: the step-1 parameters (the 10 of highest convergence rate)", "§5.3, Table 7",
                             ", ".join(sorted(paper)), f"{len(shared)} of {len(paper)} shared with the main job's "
                             f"step 1 ({', '.join(sorted(shared))})", len(shared) >= 7 or
                             ("partly" if len(shared) >= 4 else False),
                             "the CR is ours (no formula in the paper) and is estimated from one pilot run; "
                             "its ranking varies between seeds (cr_stability.json of the conventions study)"))

    # ---- our optimum's premises
    if args.optimum:
        m = load_morphology_file(args.optimum)
        for w in PAPER_SET:
            tr = simulate(m, w.scenario, measured_cycles=cycles)
            sat, lift = saturated_fraction(tr), liftoff_fraction(tr)
            rows.append(_row(f"our optimum follows its gait on {w.name}: drives at the limit ≤ 5 % of the window, "
                             "feet off the ground ≥ 90 % of the swing", "§4.4, §6",
                             "follows the trajectory without error", f"saturated {100 * sat:.1f} %, lift-off "
                             f"{100 * lift:.1f} %", bool(sat <= MAX_SATURATED and lift >= MIN_LIFTOFF)))

    table = pd.DataFrame(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    table.to_csv(args.out / "claims.csv", index=False)
    agree = (table.agrees == "yes").sum()
    text = ("# The paper's claims against the model\n\n" + header(sys.argv if argv is None else
                                                                 [sys.argv[0], *argv]) +
            f"- settings: the package's defaults, {settings.measured_cycles or C.simulation.measured_cycles} measured "
            f"cycles, {len(grid)} validation scenarios\n\n"
            f"{agree} of {len(table)} claims agree.\n\n" + table.to_markdown(index=False) + "\n")
    (args.out / "report.md").write_text(text)
    print(text)
    return table


if __name__ == "__main__":
    main()
