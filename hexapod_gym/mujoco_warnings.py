"""MuJoCo's warnings as Python warnings, and no ``MUJOCO_LOG.TXT`` in the user's directory.

Without a handler, MuJoCo prints each warning ("Nan, Inf or huge value in QACC …") to stderr and appends it to
``MUJOCO_LOG.TXT`` in the current directory.  The first ``Simulation`` installs :func:`install` 's handler
(``mujoco.set_mju_user_warning``; importing the package does not), unless the program has installed its own:
each warning becomes a :class:`MujocoWarning` through :mod:`warnings` (so ``warnings.filterwarnings``, pytest and
logging's ``captureWarnings`` see it), and MuJoCo writes no file.  The simulation still reads MuJoCo's warning
counters and ends a run with a warning as diverged (``simulation.py``); this only changes where the text goes.

MuJoCo's *errors* are not affected: the bindings raise them as ``mujoco.FatalError``.
"""

from __future__ import annotations

import logging
import warnings

import mujoco

__all__ = ["MujocoWarning", "install", "uninstall"]

_LOG = logging.getLogger("hexapod_gym.mujoco")


class MujocoWarning(RuntimeWarning):
    """A warning of MuJoCo's engine (an unstable integration, a full contact arena, …)."""


def _handler(message: str) -> None:
    # Called from MuJoCo's C code: an exception escaping here aborts the process (as ``warnings.simplefilter
    # ("error")`` would make warnings.warn do), so the text falls back to logging and nothing is raised.
    try:
        warnings.warn(message, MujocoWarning, stacklevel=2)
    except BaseException:  # noqa: BLE001
        try:
            _LOG.warning("%s", message)
        except BaseException:  # noqa: BLE001
            pass


def install(force: bool = False) -> bool:
    """Route MuJoCo's warnings through :mod:`warnings`; keep a handler someone else installed unless ``force``.

    Returns whether this module's handler is now the active one.
    """
    current = mujoco.get_mju_user_warning()
    if current is None or force or current is _handler:
        mujoco.set_mju_user_warning(_handler)
        return True
    return False


def uninstall() -> None:
    """Back to MuJoCo's default (stderr and ``MUJOCO_LOG.TXT``), if this module's handler is active."""
    if mujoco.get_mju_user_warning() is _handler:
        mujoco.set_mju_user_warning(None)
