"""Moved to :mod:`hexapod_gym.app.cli` (the command line is part of the application layer).

Kept so that ``from hexapod_gym.cli import main`` goes on working; the ``hexapod-gym`` console script and
``python -m hexapod_gym`` run ``hexapod_gym.app.cli:main``.
"""

import sys

from .app.cli import *  # noqa: F401,F403
from .app.cli import __all__, main  # noqa: F401

if __name__ == "__main__":
    sys.exit(main())
