"""Moved to :mod:`hexapod_gym.app.mo_problem`: the multi-objective hexapod problem binds the simulation to the
optimiser protocol, so it lives in the application layer above both, and ``optimizers`` stays generic.

Kept so that ``from optimizers.hexapod_mo import HexapodMOProblem`` goes on working (with a
``DeprecationWarning``); ``import optimizers`` does not import it.
"""

import warnings

from hexapod_gym.app.mo_problem import *  # noqa: F401,F403
from hexapod_gym.app.mo_problem import __all__  # noqa: F401

warnings.warn("optimizers.hexapod_mo moved to hexapod_gym.app.mo_problem; import HexapodMOProblem from there",
              DeprecationWarning, stacklevel=2)
