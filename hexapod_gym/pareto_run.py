"""Moved to :mod:`hexapod_gym.app.pareto_run` (the Pareto run is part of the application layer, above
``optimizers``).

Kept so that ``from hexapod_gym.pareto_run import run_pareto`` goes on working; new code imports
``hexapod_gym.app.pareto_run``.  Importing this module imports ``optimizers``; ``import hexapod_gym`` does not.
"""

from .app.pareto_run import *  # noqa: F401,F403
from .app.pareto_run import __all__  # noqa: F401
