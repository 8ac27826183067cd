"""How the one gait cycle period of hexapod-gym was chosen (SPEC §3, paper §4.4).

The paper walks "at the highest speed at which the robot can follow the trajectory of the foot without
any error (deformation)".  Our reading, made measurable: the shortest cycle period, on a 50 ms grid, at
which the *initial structure* on *flat ground* with the ripple gait

1. has no IK failure (every commanded foot position is reachable),
2. never drives a motor into its voltage limit, the battery voltage (the PD stays linear, so the
   commanded trajectory is not deformed by saturation: what the motors can follow, they follow), and
3. walks without falling.

A linear PD always lags a moving target a little, in proportion to speed, so the tracking error has no
natural threshold; it is printed for information.  Every period on the grid slower than the chosen one
must pass as well.

Run ``python benchmarks/choose_cycle_period.py``; it prints the sweep and the chosen period, which is
the value of ``SimulationConstants.cycle_period_s``.
"""

from __future__ import annotations

import argparse
from dataclasses import replace

import numpy as np

from hexapod_gym.constants import DEFAULT_CONSTANTS
from hexapod_gym.morphology import Morphology
from hexapod_gym.scenario import Scenario
from hexapod_gym.simulation import simulate

def sweep(periods, constants=DEFAULT_CONSTANTS):
    rows = []
    for period in periods:
        tr = simulate(Morphology(), Scenario(), constants=constants, cycle_period_s=period)
        w = tr.window
        saturated = float(np.mean(tr.saturated[w]))
        max_err = float(np.degrees(np.abs(tr.actual_angles[w] - tr.desired_angles[w]).max()))
        commanded = tr.commanded_speed * (tr.measure_stop - tr.measure_start) * tr.dt
        ok = (not tr.ik_failed[w].any()) and saturated == 0.0 and tr.completed
        rows.append(dict(period_s=period, ik_failures=int(tr.ik_failed[w].sum()), saturated_fraction=saturated,
                         max_tracking_error_deg=max_err, displacement_ratio=tr.displacement() / commanded,
                         fell=tr.fell, follows=ok))
    return rows


def main(argv=None) -> float:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--lo", type=float, default=0.6)
    ap.add_argument("--hi", type=float, default=1.5)
    ap.add_argument("--step", type=float, default=0.05)
    args = ap.parse_args(argv)
    periods = np.round(np.arange(args.lo, args.hi + 1e-9, args.step), 3)
    rows = sweep(periods)
    print(f"{'T [s]':>6} {'IK fail':>7} {'saturated':>9} {'max err [deg]':>13} {'disp/cmd':>8} follows")
    for r in rows:
        print(f"{r['period_s']:6.2f} {r['ik_failures']:7d} {r['saturated_fraction']:9.4f} "
              f"{r['max_tracking_error_deg']:13.2f} {r['displacement_ratio']:8.3f} {r['follows']}")
    # the fastest period from which every slower one on the grid also follows
    chosen = None
    for r in reversed(rows):
        if not r["follows"]:
            break
        chosen = r["period_s"]
    print(f"chosen cycle period: {chosen} s (constants: {DEFAULT_CONSTANTS.simulation.cycle_period_s} s)")
    return chosen


if __name__ == "__main__":
    main()
