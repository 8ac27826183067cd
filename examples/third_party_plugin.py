"""A complete third-party optimiser plugin: a (1+λ) evolution strategy with the 1/5 success rule.

A plugin is a subclass of ``optimizers.Optimizer`` that works in the unit cube ``[0, 1]^d`` of the box:
``_setup`` builds the state, ``_ask`` returns the next batch, ``_tell`` learns the fitness of the batch
(or of a prefix of it, when the budget truncates the last generation).  The base class maps points to the
parameter box, checks the ask/tell protocol, validates the options and snapshots the state for resuming.

Register it in one of two ways:

- at run time: ``optimizers.register("one-plus-lambda", OnePlusLambdaES)``;
- from an installed package, with an entry point in that package's ``pyproject.toml`` (discovered the first
  time the name is looked up, no import needed)::

      [project.entry-points."hexapod_gym.optimizers"]
      one-plus-lambda = "my_package.es:OnePlusLambdaES"

Then ``optimizers.minimize(problem, budget, optimizer="one-plus-lambda", options={"popsize": 8})``.

Run this file to see it minimise the quadratic stand-in problem: ``python examples/third_party_plugin.py``.
"""

from __future__ import annotations

import numpy as np

import optimizers
from optimizers import Optimizer, Option, QuadraticProblem


class OnePlusLambdaES(Optimizer):
    """(1+λ)-ES: λ Gaussian mutations of the parent per generation; the best replaces it if better.

    Step size: ``σ ← σ·exp((s − 1/5) / √(d + 1))`` with ``s`` the fraction of this generation's mutants that
    beat the parent (Rechenberg's 1/5 success rule), kept in ``[1e-8, 1]`` box widths.  Mutants are clipped to the
    box.  Starts at the problem's ``x0`` projected onto the box.  A truncated last generation is treated
    like a full one.
    """

    name = "one-plus-lambda"
    options = {
        "popsize": Option(4, "λ, mutants per generation", int, 1),
        "sigma0": Option(0.2, "initial mutation step, in box widths", float, 1e-6, 1.0),
    }

    def _setup(self) -> None:
        self.rng = np.random.default_rng(self.seed)
        self.parent = self.space.to_unit(self.space.x0_in_box())
        self.parent_fitness = np.inf
        self.sigma = self.config["sigma0"]

    def _ask(self) -> np.ndarray:
        steps = self.rng.standard_normal((self.config["popsize"], self.space.dim))
        return np.clip(self.parent + self.sigma * steps, 0.0, 1.0)

    def _tell(self, units: np.ndarray, fitnesses: np.ndarray) -> None:
        success_rate = float(np.mean(fitnesses < self.parent_fitness))
        i = int(np.argmin(fitnesses))
        if fitnesses[i] < self.parent_fitness:
            self.parent, self.parent_fitness = units[i].copy(), float(fitnesses[i])
        step = np.exp((success_rate - 0.2) / np.sqrt(self.space.dim + 1))
        self.sigma = float(np.clip(self.sigma * step, 1e-8, 1.0))


def main() -> None:
    optimizers.register("one-plus-lambda", OnePlusLambdaES, replace=True)
    problem = QuadraticProblem(dim=5, x0=np.ones(5))
    start = problem.evaluate(problem.space.x0).fitness
    result = optimizers.minimize(problem, 203, optimizer="one-plus-lambda", options={"popsize": 8}, seed=1,
                                 progress=False)
    print(f"registered plugins: {', '.join(optimizers.available())}")
    print(f"fitness at x0: {start:.4f}; best after {result.n_evaluations} evaluations: {result.best_fitness:.6f} "
          f"(optimum {problem.offset:.4f})")
    print("best parameters:", {k: round(v, 4) for k, v in result.best_parameters.items()})


if __name__ == "__main__":
    main()
