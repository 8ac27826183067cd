"""The paper's search method (§5.1): a synchronous global-best particle swarm, in the unit cube.

Each generation the whole swarm is evaluated, then every particle ``i`` moves (per component, unit-cube
units, ``r1, r2 ~ U(0, 1)`` drawn afresh for each particle and component)::

    v_i ← w·v_i + c1·r1·(p_i − x_i) + c2·r2·(g − x_i)      w = inertia, c1 = cognitive, c2 = social
    v_i ← clip(v_i, −vmax, vmax)
    x_i ← x_i + v_i

with ``p_i`` the particle's best point and ``g`` the swarm's best.  The defaults ``w = 0.9, c1 = 0.5,
c2 = 1.5`` are the settings of the authors' group; the paper ran 80 × 30 and 120 × 40
(``popsize × generations``).

Bounds: ``bounds="clip"`` (default) puts a particle that would leave the box on the bound and zeroes the
velocity component that pushed it out; ``bounds="reflect"`` mirrors the position back into the box and
reverses that velocity component.  Velocities are clamped to ``vmax`` (a fraction of the box width per
generation) before the move, so one reflection always suffices.

Start: positions uniform in the box, particle 0 at ``space.x0_in_box()`` (``start_at_x0``); velocities
uniform in ``[−vmax, vmax]``.  Partial last generation: particles that were not evaluated keep their
personal best; the swarm still moves (nothing is asked after a truncated generation in ``minimize``).
"""

from __future__ import annotations

import numpy as np

from .base import Optimizer, Option

__all__ = ["PSO"]


class PSO(Optimizer):
    """Global-best particle swarm optimisation (paper §5.1); options in :attr:`options`."""

    name = "pso"
    budget_dependence = ""  # the budget only truncates the last generation
    options = {
        "popsize": Option(80, "particles, evaluated together as one generation (paper: 80 or 120); at least 2, "
                              "the CLI's --population rule too (one particle has no swarm to learn from)", int, 2),
        "generations": Option(None, "generations; if set, the default budget is popsize × generations "
                                    "(paper: 30 or 40)", int, 1, allow_none=True),
        "inertia": Option(0.9, "w, weight of the previous velocity", float, 0.0, 1.0),
        "cognitive": Option(0.5, "c1, acceleration towards the particle's own best", float, 0.0, 4.0),
        "social": Option(1.5, "c2, acceleration towards the swarm's best", float, 0.0, 4.0),
        "vmax": Option(0.2, "velocity clamp per component, in box widths per generation", float, 1e-6, 1.0),
        "bounds": Option("clip", "what happens at the box: 'clip' (stop there, zero that velocity "
                                 "component) or 'reflect' (mirror back, reverse it)", str, choices=("clip", "reflect")),
        "start_at_x0": Option(True, "start particle 0 at the problem's x0 (projected onto the box)", bool),
    }

    def _setup(self) -> None:
        c, d = self.config, self.space.dim
        self.rng = np.random.default_rng(self.seed)
        self.x = self.rng.random((c["popsize"], d))
        if c["start_at_x0"]:
            self.x[0] = self.space.to_unit(self.space.x0_in_box())
        self.v = self.rng.uniform(-c["vmax"], c["vmax"], (c["popsize"], d))
        self.p = self.x.copy()
        self.p_fitness = np.full(c["popsize"], np.inf)

    def default_budget(self) -> int | None:
        g = self.config["generations"]
        return None if g is None else self.config["popsize"] * g

    def _ask(self) -> np.ndarray:
        return self.x.copy()

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        c, n = self.config, len(units)
        better = fitnesses < self.p_fitness[:n]
        self.p[:n][better] = units[better]
        self.p_fitness[:n][better] = fitnesses[better]
        g = self.p[int(np.argmin(self.p_fitness))]
        r1, r2 = self.rng.random(self.x.shape), self.rng.random(self.x.shape)
        v = c["inertia"] * self.v + c["cognitive"] * r1 * (self.p - self.x) + c["social"] * r2 * (g - self.x)
        v = np.clip(v, -c["vmax"], c["vmax"])
        x = self.x + v
        out = (x < 0.0) | (x > 1.0)
        if c["bounds"] == "clip":
            x = np.clip(x, 0.0, 1.0)
            v[out] = 0.0
        else:
            x = np.where(x < 0.0, -x, np.where(x > 1.0, 2.0 - x, x))
            v[out] = -v[out]
        self.x, self.v = x, v
