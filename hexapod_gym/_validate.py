"""Small input checks shared by the public entry points (one place, one wording).

The rule for numbers:

- :func:`integer`: an ``int`` or a NumPy integer; a bool, a float (even ``2.0``) or a string is refused, never
  rounded or parsed.
- :func:`real`: an ``int``, a ``float`` or a NumPy integer or floating scalar (``np.float32`` included);
  a bool, a string, a complex number or NaN is refused, infinity too unless allowed.
- On the command line, :func:`parse_integer` and :func:`parse_real`: ASCII decimal literals only (``12``,
  ``-0.5``, ``1e-3``); Python's own ``int``/``float`` would also take Arabic-Indic or full-width digits,
  ``1_0``, surrounding blanks, ``inf`` and ``nan``.

Each raises a one-line ``ValueError`` naming the argument and the valid range.  (The optimiser package,
which cannot import this one, applies the same rule in ``optimizers.base.as_integer``/``as_real``;
``tests/test_attacks_inputs.py`` checks that the two agree.)
"""

from __future__ import annotations

import math
import re

import numpy as np

__all__ = ["integer", "real", "parse_integer", "parse_real", "INTEGER_LITERAL", "REAL_LITERAL"]

#: An integer as written on a command line: an optional sign and ASCII digits.
INTEGER_LITERAL = re.compile(r"[+-]?[0-9]+")
#: A decimal number as written on a command line: optional sign, ASCII digits with an optional fraction, optional
#: exponent (``[0-9]``, not ``\d``, which matches any script's digits).
REAL_LITERAL = re.compile(r"[+-]?([0-9]+(\.[0-9]*)?|\.[0-9]+)([eE][+-]?[0-9]+)?")


def _interval(low, high, low_open=False, high_open=False) -> str:
    left = "(-inf" if low is None else f"{'(' if low_open else '['}{low:g}"
    right = "inf)" if high is None else f"{high:g}{')' if high_open else ']'}"
    return f"{left}, {right}"


def integer(name: str, value, low: int | None = None, high: int | None = None) -> int:
    """``value`` as an ``int`` in [``low``, ``high``] (module docstring), else a ``ValueError`` naming ``name``."""
    if isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, np.integer)):
        raise ValueError(f"{name} must be an integer in {_interval(low, high)}, got {type(value).__name__} "
                         f"{value!r}")
    value = int(value)
    if (low is not None and value < low) or (high is not None and value > high):
        raise ValueError(f"{name} must be an integer in {_interval(low, high)}, got {value!r}")
    return value


def real(name: str, value, low: float | None = None, high: float | None = None, *, low_open: bool = False,
         high_open: bool = False, finite: bool = True, unit: str = "") -> float:
    """``value`` as a ``float`` in the interval (closed unless ``low_open``/``high_open``; module docstring),
    else a ``ValueError`` naming ``name`` (and ``unit``, e.g. ``"s"``)."""
    interval = _interval(low, high, low_open, high_open) + (f" {unit}" if unit else "")
    what = "a finite number" if finite else "a number"
    if (isinstance(value, (bool, np.bool_)) or not isinstance(value, (int, float, np.integer, np.floating))):
        raise ValueError(f"{name} must be {what} in {interval}, got {type(value).__name__} {value!r}")
    try:
        v = float(value)
    except OverflowError:  # an int beyond the largest float (about 1.8e308)
        raise ValueError(f"{name} must be {what} in {interval}, got an integer too large for a float") from None
    if math.isnan(v) or (finite and math.isinf(v)):
        raise ValueError(f"{name} must be {what} in {interval}, got {v!r}")
    if low is not None and (v <= low if low_open else v < low):
        raise ValueError(f"{name} must be {what} in {interval}, got {v!r}")
    if high is not None and (v >= high if high_open else v > high):
        raise ValueError(f"{name} must be {what} in {interval}, got {v!r}")
    return v


def parse_integer(name: str, text: str, low: int | None = None, high: int | None = None) -> int:
    """An ASCII decimal integer literal (``-3``, ``12``) as an ``int`` in range, else a ``ValueError``."""
    if not (isinstance(text, str) and INTEGER_LITERAL.fullmatch(text)):
        raise ValueError(f"{name} must be an integer in {_interval(low, high)} written in ASCII digits, got {text!r}")
    return integer(name, int(text), low, high)


def parse_real(name: str, text: str, low: float | None = None, high: float | None = None, **kwargs) -> float:
    """An ASCII decimal literal (``-0.5``, ``3``, ``1e-3``; no ``inf``/``nan``) as a finite ``float``, else a
    ``ValueError`` naming ``name``; ``low``/``high``/``kwargs`` as :func:`real`.  The one rule for numbers written
    as text (the command line, study and scenario files, quantities with units, best-known files): stricter than
    ``float()``, which also takes "1_0" (= 10), surrounding spaces, "infinity", "nan" and other scripts' digits."""
    if not isinstance(text, str):
        raise ValueError(f"{name}: must be a number written as text, got {type(text).__name__} {text!r:.60}")
    if text.strip().lower().lstrip("+-") in ("nan", "inf", "infinity"):
        raise ValueError(f"{name}: {text!r} is not finite")
    if not REAL_LITERAL.fullmatch(text):
        raise ValueError(f"{name}: {text!r} is not a number (write a decimal such as 0.1 or 1e-3)")
    value = float(text)
    if not math.isfinite(value):
        raise ValueError(f"{name}: {text!r} is not finite (the largest float is about 1.8e308)")
    if low is None and high is None and not kwargs:
        return value
    return real(name, value, low, high, **kwargs)
