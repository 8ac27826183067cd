"""How the one gait cycle period of hexapod-gym is chosen (paper §4.4).

The paper walks "at the highest speed at which the robot can follow the trajectory of the foot without
any error (deformation)".  Our reading, made measurable: the shortest cycle period, on a 50 ms grid, at
which the *initial structure*, with the ripple gait, on *each of the paper's three optimisation scenarios*
(flat, 30° uphill, 30° downhill):

1. has no IK failure (every commanded foot position is reachable),
2. has no drive at its voltage limit (the battery voltage) for more than ``--max-saturated`` (1 %) of the
   measured window, so the commanded trajectory is not deformed by saturation,
3. has its feet off the ground for at least ``--min-liftoff`` (95 %) of the planned swing samples (a foot
   that drags is not following its trajectory),
4. tracks its foot trajectory within ``--max-foot-error`` (2.5 mm RMS, 5 % of the initial 50 mm step
   height) — the foot-centre position from the actual joint angles against the commanded one, and
5. walks without falling.

Every period on the grid slower than the chosen one must pass as well.  Run
``python benchmarks/choose_cycle_period.py``; it prints the sweep and the chosen period, which is the value of
``SimulationConstants.cycle_period_s``.
"""

from __future__ import annotations

import argparse

import numpy as np

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.diagnostics import foot_tracking_error, liftoff_fraction, saturated_fraction
from hexapod_gym.morphology import Morphology
from hexapod_gym.scenario import Scenario
from hexapod_gym.simulation import simulate

SLOPES = (0.0, 30.0, -30.0)


def check(period_s: float, constants=DEFAULT_CONSTANTS, max_saturated=0.01, min_liftoff=0.95,
          max_foot_error=2.5e-3) -> dict:
    row = dict(period_s=period_s, follows=True)
    for slope in SLOPES:
        tr = simulate(Morphology(), Scenario(slope_deg=slope), constants=constants, cycle_period_s=period_s)
        sat, lift, err = saturated_fraction(tr), liftoff_fraction(tr), foot_tracking_error(tr)
        ok = (not tr.ik_failed[tr.window].any() and sat <= max_saturated and lift >= min_liftoff
              and err <= max_foot_error and tr.completed)
        row.update({f"sat{slope:+.0f}": sat, f"lift{slope:+.0f}": lift, f"err{slope:+.0f}": err})
        row["follows"] &= bool(ok)
    return row


def main(argv=None) -> float | None:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lo", type=float, default=0.9)
    ap.add_argument("--hi", type=float, default=1.6)
    ap.add_argument("--step", type=float, default=0.05)
    ap.add_argument("--max-saturated", type=float, default=0.01)
    ap.add_argument("--min-liftoff", type=float, default=0.95)
    ap.add_argument("--max-foot-error", type=float, default=2.5e-3, help="[m]")
    args = ap.parse_args(argv)
    periods = np.round(np.arange(args.lo, args.hi + 1e-9, args.step), 3)
    rows = [check(float(p), max_saturated=args.max_saturated, min_liftoff=args.min_liftoff,
                  max_foot_error=args.max_foot_error) for p in periods]
    print(f"{'T [s]':>6} " + " ".join(f"{'sat' + s:>7} {'lift' + s:>7} {'err' + s + ' mm':>10}"
                                     for s in ("+0", "+30", "-30")) + "  follows")
    for r in rows:
        cells = " ".join(f"{r['sat' + s]:7.3f} {r['lift' + s]:7.3f} {1e3 * r['err' + s]:10.2f}"
                         for s in ("+0", "+30", "-30"))
        print(f"{r['period_s']:6.2f} {cells}  {r['follows']}")
    chosen = None
    for r in reversed(rows):  # the fastest period from which every slower one on the grid also follows
        if not r["follows"]:
            break
        chosen = r["period_s"]
    print(f"chosen cycle period: {chosen} s (constants: {DEFAULT_CONSTANTS.simulation.cycle_period_s} s)")
    return chosen


if __name__ == "__main__":
    main()
