"""Small input checks shared by the public entry points (one place, one wording)."""

from __future__ import annotations

import math
import numbers


def is_whole(value, *, minimum: int | None = None) -> bool:
    """``value`` is a whole number (an ``int``, or a finite float with no fraction; not a bool) ≥ ``minimum``.

    Never raises: ``inf``, ``nan``, strings and other objects are simply not whole numbers.
    """
    if isinstance(value, bool) or not isinstance(value, numbers.Real):
        return False
    if not isinstance(value, numbers.Integral):
        if not math.isfinite(value) or not float(value).is_integer():
            return False
    return minimum is None or value >= minimum
