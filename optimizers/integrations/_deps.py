"""Optional dependencies: import one, or fail with a one-line message naming the extra that installs it."""

from __future__ import annotations

import importlib

__all__ = ["MissingDependency", "require", "install_hint"]


class MissingDependency(ImportError, ValueError):
    """An optional package is not installed.  A ``ValueError`` too, so the CLI reports it as a user error."""


def install_hint(extra: str) -> str:
    return f"pip install 'hexapod-gym[{extra}]'"


def require(module: str, extra: str, what: str):
    """``import module``, or raise :class:`MissingDependency` saying that ``what`` needs ``extra``."""
    try:
        return importlib.import_module(module)
    except ImportError:
        raise MissingDependency(f"{what} needs the package {module!r}: {install_hint(extra)}") from None
