"""The adapters' checks in one place: a point before it is evaluated (its type, shape, finiteness and box), and
the ``constraints`` switch.

A library that hands an adapter a point outside the box, a short vector, a string or NaN gets a ``TypeError``
or ``ValueError`` naming the argument (and the parameter), never a number computed from it.
"""

from __future__ import annotations

from collections.abc import Mapping

import numpy as np

from ..problem import ParameterSpace

__all__ = ["check_point", "check_params", "check_constraints"]


def check_point(space: ParameterSpace, x, name: str = "x", *, box: bool = True) -> np.ndarray:
    """``x`` as a float vector of ``space``: ``space.dim`` finite real numbers inside ``[lower, upper]`` (the box
    is not checked with ``box=False``: a point already evaluated, logged as it was)."""
    what = f"{name} must be a sequence of {space.dim} real numbers ({', '.join(space.names[:2])}, …)"
    if isinstance(x, (str, bytes, Mapping)):
        raise TypeError(f"{what}, got {type(x).__name__} {x!r:.60}")
    try:
        arr = np.asarray(x)
    except (TypeError, ValueError) as exc:
        raise TypeError(f"{what}: {exc}") from None
    if arr.dtype.kind not in "iuf":  # bool, str, object (a mixture), complex: not converted
        raise TypeError(f"{what}, got {arr.dtype} values {x!r:.60}")
    if arr.shape != (space.dim,):
        raise ValueError(f"{what}, got shape {arr.shape}")
    arr = arr.astype(float)
    bad = np.flatnonzero(~np.isfinite(arr))
    if bad.size:
        i = int(bad[0])
        raise ValueError(f"{name}[{i}] ({space.names[i]}) must be finite, got {float(arr[i])!r}")
    outside = np.flatnonzero((arr < space.lower) | (arr > space.upper)) if box else ()
    if len(outside):
        i = int(outside[0])
        raise ValueError(f"{name}[{i}] ({space.names[i]}) = {float(arr[i])!r} is outside the box "
                         f"[{float(space.lower[i])!r}, {float(space.upper[i])!r}]")
    return arr


def check_params(space: ParameterSpace, params, name: str = "params") -> np.ndarray:
    """``params`` (parameter name → value, every parameter) as a checked vector (:func:`check_point`)."""
    if not isinstance(params, Mapping):
        raise TypeError(f"{name} must be a mapping of parameter names to values, got {type(params).__name__}")
    unknown = [k for k in params if k not in space.names]
    missing = [k for k in space.names if k not in params]
    if unknown or missing:
        raise ValueError(f"{name}: " + "; ".join(filter(None, (
            unknown and f"unknown parameter(s) {', '.join(map(repr, unknown))}",
            missing and f"missing parameter(s) {', '.join(missing)}"))))
    return check_point(space, [params[k] for k in space.names], name)


def check_constraints(problem, constraints) -> bool:
    """The adapters' ``constraints`` argument: ``True`` tells the library the problem's constraint values (which
    it must then have, ``problem.constraint_names``), ``False`` leaves them to the penalised fitness."""
    if not isinstance(constraints, bool):
        raise ValueError(f"constraints must be True or False, got {constraints!r}")
    if constraints and not problem.constraint_names:
        raise ValueError(f"constraints=True needs a problem with constraint_names; {type(problem).__name__} has none")
    return constraints
