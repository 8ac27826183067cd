"""What a run of the main job is asked to do: its defaults (imported by the command line's parser, so this module
stays light: no optimiser is imported here)."""

from __future__ import annotations

__all__ = ["DEFAULT_BUDGET", "DEFAULT_POPULATION", "PAPER_POPULATION", "PAPER_GENERATIONS"]

#: Default budget of ``optimize``: about 10 minutes on a 2-core machine (2 workers, ≈ 0.4 s per
#: evaluation each including overheads; measured, see the README's performance table).
DEFAULT_BUDGET = 1200
#: Default population of the inner PSO (and of population-based plugins).
DEFAULT_POPULATION = 40
#: The paper's PSO settings for ``--paper`` (§5.4: 80 × 30 per step).
PAPER_POPULATION, PAPER_GENERATIONS = 80, 30
