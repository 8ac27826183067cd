"""Moved to :mod:`hexapod_gym.app.runs` (the main job is part of the application layer, above ``optimizers``).

Kept so that ``from hexapod_gym.runs import run_optimization`` goes on working; new code imports
``hexapod_gym.app.runs``.  Importing this module imports ``optimizers``; ``import hexapod_gym`` does not.
"""

from .app.runs import *  # noqa: F401,F403
from .app.runs import __all__  # noqa: F401
