"""The one-at-a-time screen that chose the ``pair`` instance's two parameters (``hexapod_gym.instances.PAIR``).

Each of the 19 parameters at its lower and at its upper search limit, the others at the initial structure, on
the paper's Eq. 13 set with one measured cycle; prints each parameter's two fitnesses, their range and whether
each design is feasible (every constraint value ≤ 0).  ``python benchmarks/instance_screen.py``; the output
is kept in ``benchmarks/reference/instances/pair_screen.txt``.
"""

from __future__ import annotations

from hexapod_gym.app.problem import HexapodProblem
from hexapod_gym.fitness import EvaluationSettings


def main() -> None:
    p = HexapodProblem(settings=EvaluationSettings(measured_cycles=1))
    x0 = p.space.x0
    points = []
    for i in range(p.space.dim):
        for bound in (p.space.lower[i], p.space.upper[i]):
            x = x0.copy()
            x[i] = bound
            points.append(x)
    ev = p.evaluate_batch([x0, *points])
    print("x0", ev[0].fitness)
    for i, n in enumerate(p.space.names):
        a, b = ev[1 + 2 * i], ev[2 + 2 * i]
        print(f"{n:28s} lo {a.fitness:8.4f} hi {b.fitness:8.4f} range {abs(a.fitness - b.fitness):7.4f} "
              f"feas {a.feasible} {b.feasible}")


if __name__ == "__main__":
    main()
