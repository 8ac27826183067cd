"""The conventions study: which readings of what the paper leaves open make our model behave like its robot.

Every modelling convention that the paper (Burkus et al., Machines 2022) does not fix is a named option
(``constants.WalkingConstants``, ``MotorConstants.gearhead_efficiency``, ``SimulationConstants``, the
scenario friction and ``EvaluationSettings``).  For each *variant* — one reading, or a combination — this evaluates
the initial structure and the six Table 7 structures on the paper's Eq. 13 set and reports, against the
paper's own evidence:

* ``rho``: Spearman rank correlation between our Eq. 13 fitness and the paper's for the six Table 7
  structures (the paper: 7.34, 7.04, 7.18, 7.23, 6.65, 6.68);
* ``final``: our Eq. 13 fitness of the paper's final structure (two-step second step, 120 × 40; paper 6.68);
* ``dE``, ``dR``, ``dT``: its 3-scenario average change of energy, rotation and torque differences against the
  initial structure (paper Table 8: −22.16 %, −61.83 %, −49.13 %) and ``signs`` (how many of the three
  have the paper's sign);
* ``fE0``: the initial structure's flat-ground energy per metre (paper 2881 J/m);
* the physical checks of the paper's premises for the initial structure on flat and ±30°: ``sat`` the
  largest fraction of the window with a drive at its voltage limit, ``lift`` the smallest fraction of the
  planned swing samples with the foot off the ground, ``slip`` the largest median mid-stance foot slip
  [mm] (initial and final structure), ``up40`` the initial structure's progress on 40° uphill;
* ``t3``: the wall time of one 3-scenario evaluation [s] (median of 3; a longer cycle costs time).

``python benchmarks/paper_conventions.py`` runs every variant;
``--quick`` runs the defaults with one measured cycle (the smoke test); ``--variants a,b`` picks some.
Results: ``benchmarks/results/paper_conventions/study.csv`` and a Markdown table printed and written beside it.
"""

from __future__ import annotations

import argparse
import math
import statistics
import time
from dataclasses import dataclass, field, replace
from pathlib import Path

import numpy as np
from scipy.stats import spearmanr

from hexapod_gym.constants import DEFAULT_CONSTANTS, PhysicalConstants
from hexapod_gym.diagnostics import foot_tracking_error, liftoff_fraction, saturated_fraction, stance_slip
from hexapod_gym.evaluate import evaluate
from hexapod_gym.fitness import EvaluationSettings
from hexapod_gym.morphology import Morphology, paper_optimum
from hexapod_gym.scenario import Scenario
from hexapod_gym.scenarios import PAPER_SET, WeightedScenario

OUT = Path(__file__).resolve().parent / "results" / "paper_conventions"

#: The paper's Table 7 columns and their Eq. 13 fitness.
TABLE7 = {"all_80x30": 7.34, "all_120x40": 7.04, "two_step_first_80x30": 7.18, "two_step_first_120x40": 7.23,
          "two_step_second_80x30": 6.65, "two_step_second_120x40": 6.68}
FINAL = "two_step_second_120x40"
#: Paper Table 8: 3-scenario average change of the final structure [%].
TABLE8 = {"energy": -22.16, "rotation": -61.83, "torque": -49.13}
PAPER_FLAT_ENERGY = 2881.0


@dataclass(frozen=True)
class Variant:
    """One reading of the open conventions: the constants, the scenario friction and the settings."""

    name: str
    constants: PhysicalConstants = DEFAULT_CONSTANTS
    friction: float | None = None  # None: the scenario default
    settings: dict = field(default_factory=dict)
    doc: str = ""

    def evaluation_settings(self, measured_cycles: int | None = None) -> EvaluationSettings:
        return EvaluationSettings(constants=self.constants, measured_cycles=measured_cycles, **self.settings)

    def scenarios(self) -> tuple[WeightedScenario, ...]:
        if self.friction is None:
            return PAPER_SET
        return tuple(WeightedScenario(w.name, replace(w.scenario, friction=self.friction), w.weight) for w in PAPER_SET)


def _with(c: PhysicalConstants, **groups) -> PhysicalConstants:
    """``c`` with fields of its groups replaced: ``_with(c, walking=dict(swing_profile="sine"))``."""
    return replace(c, **{g: replace(getattr(c, g), **kv) for g, kv in groups.items()})


def _pd(kp: float, ki: float = 0.0) -> dict:
    """Drive gains with the derivative gain scaled to keep the default's damping ratio ((Kd + K) ∝ √Kp)."""
    d, k = DEFAULT_CONSTANTS.drive, DEFAULT_CONSTANTS.motor.backemf_constant
    kd = (d.kd_volt_s_per_rad + k) * math.sqrt(kp / d.kp_volt_per_rad) - k
    return dict(drive=dict(kp_volt_per_rad=kp, kd_volt_s_per_rad=kd, ki_volt_per_rad_s=ki))


#: The model's conventions before this study (cosine swing, Y offsets from the centre line, μ = 1).
PREVIOUS = _with(DEFAULT_CONSTANTS, walking=dict(swing_profile="cosine", y_offset_reference="centre"),
                 friction=dict(foot_ground=DEFAULT_CONSTANTS.friction.paper_coulomb))

#: Each reading as a change of the constants, the scenario friction or the settings, with what it means.
MODIFIERS: dict[str, tuple[dict, dict, str]] = {
    "cosine": (dict(walking=dict(swing_profile="cosine")), {}, "swing lift z = h·(1 − cos 2πs)/2"),
    "sine": (dict(walking=dict(swing_profile="sine")), {}, "swing lift z = h·sin πs"),
    "hip_y": (dict(walking=dict(y_offset_reference="hip")), {}, "Y offsets from each coxa"),
    "centre_y": (dict(walking=dict(y_offset_reference="centre")), {}, "Y offsets from the centre line"),
    "hip_z": (dict(walking=dict(foot_height_reference="hip")), {}, "feet body_height below each coxa"),
    "x_forward": (dict(walking=dict(outer_x_offset="forward")), {}, "outer X offset moves both outer pairs forward"),
    "mu1": (dict(friction=dict(foot_ground=DEFAULT_CONSTANTS.friction.paper_coulomb)), {},
            "Coulomb μ = 1 (paper Table 2)"),
    "mu2": (dict(friction=dict(foot_ground=2.0)), {}, "non-slip feet, μ = 2"),
    "period1.2": (dict(simulation=dict(cycle_period_s=1.2)), {}, "cycle period 1.2 s"),
    "eta0.62": (dict(motor=dict(gearhead_efficiency=0.62)), {}, "4-stage planetary gearhead, η = 0.62"),
    "kp10": (_pd(10.0), {}, "stiffer PD drive, Kp = 10 V/rad"),
    "pid": (_pd(3.0, 3.0), {}, "PID drive, Ki = 3 V/(rad·s)"),
    "rot_nominal": ({}, dict(rotation_reference="nominal"), "f_r about the nominal orientation"),
    "torque_leg": ({}, dict(torque_units="leg"), "f_τ over all 18 leg units"),
    "step1ms": (dict(simulation=dict(timestep=0.001, cycle_period_s=1.05)), {},
                "a 1 ms physics step with the 1.05 s cycle chosen on it (not converged: timestep_convergence.py)"),
}
BASES = {"previous": (PREVIOUS, "the model before this study"), "defaults": (DEFAULT_CONSTANTS, "the chosen defaults")}


def variant(name: str) -> Variant:
    """``base[+modifier…]``: a base (``previous`` or ``defaults``) with readings applied in order."""
    base, *mods = name.split("+")
    if base not in BASES or any(m not in MODIFIERS for m in mods):
        raise ValueError(f"variant {name!r}: write base[+modifier…] with base in {', '.join(BASES)} and modifiers "
                         f"in {', '.join(MODIFIERS)}")
    c, doc = BASES[base]
    settings, docs = {}, [doc]
    for m in mods:
        groups, st, text = MODIFIERS[m]
        for g, kv in groups.items():
            c = _with(c, **{g: kv})
        settings.update(st)
        docs.append(text)
    return Variant(name, c, c.friction.foot_ground, settings, doc="; ".join(docs))


#: The variants of the study table: each reading alone on the previous model, the chosen defaults, and the
#: defaults with each alternative reading.
STUDY = ("previous", "previous+sine", "previous+hip_y", "previous+mu2", "previous+hip_z", "previous+x_forward",
         "previous+period1.2", "previous+eta0.62", "previous+kp10", "previous+pid", "previous+rot_nominal",
         "previous+torque_leg", "defaults", "defaults+cosine", "defaults+centre_y", "defaults+mu1", "defaults+hip_z",
         "defaults+x_forward", "defaults+period1.2", "defaults+eta0.62", "defaults+kp10", "defaults+pid",
         "defaults+rot_nominal", "defaults+torque_leg", "defaults+step1ms")


def _premises(m: Morphology, scenario: Scenario, constants: PhysicalConstants, measured_cycles: int | None) -> dict:
    """The paper's premises on one simulation (``hexapod_gym.diagnostics``)."""
    slip = stance_slip(m, scenario, constants=constants, measured_cycles=measured_cycles)
    tr = slip.trace
    commanded = tr.commanded_speed * (tr.planned_stop - tr.measure_start) * tr.dt
    return dict(slip_mm=1e3 * slip.median_contact, slipc_mm=1e3 * slip.median_centre, lift=liftoff_fraction(tr),
                sat=saturated_fraction(tr), err_mm=1e3 * foot_tracking_error(tr),
                progress=tr.displacement() / commanded)


def study(variant: Variant, measured_cycles: int | None = None, timing_repeats: int = 3) -> dict:
    settings = variant.evaluation_settings(measured_cycles)
    scen = variant.scenarios()
    res = {col: evaluate(paper_optimum(col), scen, settings) for col in TABLE7}
    init = evaluate(Morphology(), scen, settings)
    ours = [res[c].multi_fitness for c in TABLE7]
    rho = spearmanr(ours, list(TABLE7.values())).statistic
    final = res[FINAL]
    change = {}
    for obj in TABLE8:
        ratios = [getattr(final.objectives[w.name], obj) / getattr(init.objectives[w.name], obj) for w in scen]
        change[obj] = 100 * (float(np.mean(ratios)) - 1)
    signs = sum(np.sign(change[o]) == np.sign(TABLE8[o]) for o in TABLE8)
    phys = {}
    friction = scen[0].scenario.friction
    for label, m in (("initial", Morphology()), ("final", paper_optimum(FINAL))):
        for slope in (0.0, 30.0, -30.0):
            phys[(label, slope)] = _premises(m, Scenario(slope_deg=slope, friction=friction),
                                                                variant.constants, measured_cycles)
    up40 = _premises(Morphology(), Scenario(slope_deg=40.0, friction=friction), variant.constants,
                                        measured_cycles)["progress"]
    times = []
    for _ in range(timing_repeats):
        t0 = time.perf_counter()
        evaluate(paper_optimum(FINAL), scen, settings)
        times.append(time.perf_counter() - t0)
    initial_phys = [phys[("initial", s)] for s in (0.0, 30.0, -30.0)]
    return dict(
        variant=variant.name, doc=variant.doc, rho=float(rho), final=final.multi_fitness,
        **{f"fit_{c}": f for c, f in zip(TABLE7, ours)},
        dE=change["energy"], dR=change["rotation"], dT=change["torque"], signs=int(signs),
        fE0=init.objectives["flat"].energy,
        sat=max(p["sat"] for p in initial_phys), lift=min(p["lift"] for p in initial_phys),
        err=max(p["err_mm"] for p in initial_phys),
        slip=max(p["slip_mm"] for p in phys.values()), slipc=max(p["slipc_mm"] for p in phys.values()),
        slip_initial=max(p["slip_mm"] for p in initial_phys), up40=up40, t3=statistics.median(times),
    )


COLUMNS = ("variant", "rho", "final", "dE", "dR", "dT", "signs", "fE0", "sat", "lift", "err", "slip_initial", "slip",
           "slipc", "up40", "t3")


def markdown(rows: list[dict]) -> str:
    head = "| " + " | ".join(COLUMNS) + " |\n|" + "---|" * len(COLUMNS) + "\n"
    fmt = {"rho": "{:+.2f}", "final": "{:.2f}", "dE": "{:+.1f}", "dR": "{:+.1f}", "dT": "{:+.1f}", "signs": "{}",
           "fE0": "{:.0f}", "sat": "{:.3f}", "lift": "{:.3f}", "err": "{:.2f}", "slip_initial": "{:.2f}",
           "slip": "{:.2f}", "slipc": "{:.2f}", "up40": "{:.2f}", "t3": "{:.2f}"}
    lines = ["| " + " | ".join(str(r[c]) if c == "variant" else fmt[c].format(r[c]) for c in COLUMNS) + " |"
             for r in rows]
    return head + "\n".join(lines) + "\n"


def cr_stability(histories: list[Path], n_boot: int = 200, seed: int = 0, top_k: int = 10) -> dict:
    """How stable the convergence-rate ranking of full-parameter runs is (paper §5.3: the CR "determined by the
    previously performed 19-parameter-based optimizations").

    Each history (a run directory's ``history.csv``; of a two-step run only its pilot, the phase over all 19
    parameters, is used) gives a CR per parameter (``optimizers.convergence``); bootstrap resamples of its
    evaluations give the spread: the median Spearman ρ between a resample's CR and the whole run's, and how many
    of the top-``top_k`` parameters a resample shares with the whole run's top-``top_k``.  With two or more runs,
    the ρ between runs (different seeds) too.
    """
    import pandas as pd

    from hexapod_gym.morphology import PARAMETERS
    from optimizers.convergence import convergence_rate
    from optimizers.problem import ParameterSpace

    space = ParameterSpace(tuple(p.name for p in PARAMETERS), np.array([p.lower for p in PARAMETERS]),
                           np.array([p.upper for p in PARAMETERS]), np.array([p.initial for p in PARAMETERS]))
    rng = np.random.default_rng(seed)
    out, crs = {}, []
    for path in histories:
        h = pd.read_csv(path)
        if "phase" in h.columns:
            h = h[h["phase"] == "pilot"]
        cr = convergence_rate(h, space)
        crs.append(cr)
        top = set(cr.sort_values(ascending=False).index[:top_k])
        rhos, shared = [], []
        for _ in range(n_boot):
            b = convergence_rate(h.iloc[rng.integers(0, len(h), len(h))], space)
            rhos.append(spearmanr(b, cr).statistic)
            shared.append(len(top & set(b.sort_values(ascending=False).index[:top_k])))
        out[str(path)] = dict(n=len(h), ranking=list(cr.sort_values(ascending=False).index),
                              bootstrap_rho_median=float(np.median(rhos)),
                              bootstrap_rho_iqr=[float(q) for q in np.percentile(rhos, [25, 75])],
                              bootstrap_top_shared_median=float(np.median(shared)))
    if len(crs) > 1:
        out["between_runs_rho"] = [float(spearmanr(a, b).statistic) for i, a in enumerate(crs) for b in crs[i + 1:]]
    return out


def main(argv=None) -> list[dict]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--quick", action="store_true", help="the defaults only, one measured cycle (smoke test)")
    ap.add_argument("--variants", help="comma-separated variant names (default: all)")
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--cr", type=Path, nargs="+", metavar="HISTORY",
                    help="instead of the variants: the CR ranking's stability from these history.csv files")
    args = ap.parse_args(argv)
    if args.cr:
        import json

        report = cr_stability(args.cr)
        print(json.dumps(report, indent=2))
        return [report]
    names = args.variants.split(",") if args.variants else (["defaults"] if args.quick else list(STUDY))
    try:
        chosen = [variant(n) for n in names]
    except ValueError as exc:
        ap.error(str(exc))
    rows = []
    for v in chosen:
        rows.append(study(v, measured_cycles=1 if args.quick else None, timing_repeats=1 if args.quick else 3))
        print(markdown(rows[-1:]).splitlines()[-1], flush=True)
    import pandas as pd

    args.out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(rows).to_csv(args.out / "study.csv", index=False)
    text = markdown(rows)
    (args.out / "study.md").write_text(text)
    print(text)
    return rows


if __name__ == "__main__":
    main()
