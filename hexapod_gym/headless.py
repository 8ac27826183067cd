"""Offscreen rendering on a machine with no display: EGL, unless the user chose a GL backend.

Set where rendering starts (:func:`use_headless_gl`), not when the package is imported: a program that never
renders keeps its environment as it was.
"""

from __future__ import annotations

import os
import sys

__all__ = ["use_headless_gl", "headless"]


def headless() -> bool:
    """Linux with no X or Wayland display."""
    return sys.platform.startswith("linux") and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY"))


def use_headless_gl() -> None:
    """On a headless Linux machine where ``MUJOCO_GL`` is unset, render with EGL.

    Gymnasium's renderer reads ``MUJOCO_GL`` when it starts, so the variable is set; MuJoCo's own
    ``mujoco.Renderer`` took its GL context class when ``mujoco`` was imported (GLFW, which needs a display), so
    that choice is replaced by EGL's, as ``MUJOCO_GL=egl`` at import would have made it.  A backend the user chose
    (``MUJOCO_GL`` set) is left alone.
    """
    if not headless() or "MUJOCO_GL" in os.environ:
        return
    os.environ["MUJOCO_GL"] = "egl"
    from mujoco.egl import GLContext
    from mujoco.rendering.classic import gl_context

    gl_context.GLContext = GLContext
