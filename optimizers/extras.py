"""Optional dependencies: the extra of ``hexapod-gym`` that installs each, and the error when one is missing.

The core install runs the environments and the paper's optimisers (PSO, CMA-ES, nevergrad, two-step);
each other feature names its extra in a one-line error, e.g. ``optimizer 'ga' needs pymoo: pip install
'hexapod-gym[ga]'`` (the extras are declared in ``pyproject.toml``).
"""

from __future__ import annotations

import importlib
from types import ModuleType

__all__ = ["EXTRAS", "MissingExtraError", "require", "missing_extra"]

#: Top-level module → the extra that installs it.
EXTRAS = {"pymoo": "ga", "distributed": "dask", "dask": "dask", "optuna": "optuna", "cmaes": "optuna", "ioh": "ioh",
          "pyarrow": "parquet", "imageio_ffmpeg": "video", "stable_baselines3": "rl", "torch": "rl"}


class MissingExtraError(ImportError, ValueError):
    """A feature's optional dependency is not installed (a ``ValueError`` too, so CLIs report it in one line)."""


def missing_extra(exc: ModuleNotFoundError, feature: str) -> MissingExtraError | None:
    """The error to raise for ``exc`` if the missing module is an optional dependency, else ``None``."""
    top = (exc.name or "").split(".")[0]
    if top not in EXTRAS:
        return None
    return MissingExtraError(f"{feature} needs {top}, which is not installed: pip install "
                             f"'hexapod-gym[{EXTRAS[top]}]'", name=top)


def require(module: str, feature: str) -> ModuleType:
    """Import ``module``, or raise :class:`MissingExtraError` naming ``feature`` and the extra to install."""
    try:
        return importlib.import_module(module)
    except ModuleNotFoundError as exc:
        error = missing_extra(exc, feature)
        if error is None:
            raise
        raise error from None
