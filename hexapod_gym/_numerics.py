"""Arithmetic whose bits do not depend on the host's CPU.

NumPy picks kernels by the CPU it runs on: its trigonometric and inverse functions (``np.sin``, ``np.arctan2``, …)
have AVX2 and AVX-512 versions beside the portable one, and it hands ``np.dot``, ``@``, ``np.polyfit`` and
``np.linalg`` to BLAS and LAPACK, whose kernels OpenBLAS picks by CPU too.  Each version rounds some results
differently in the last bit, so a simulation that goes through them reproduces its bits only on CPUs of the same
kind.  Everything the simulation, the objectives, the fitness and the envs' rewards compute goes through these
instead:

* products and sums: elementwise products (one correctly rounded operation each) summed by ``np.add.reduce``,
  whose order NumPy fixes (pairwise, in its own code) whatever the CPU;
* elementary functions: Python's :mod:`math`, element by element (the C library's functions; on x86-64 glibc
  picks one version for every CPU with FMA, that is every CPU since 2013), and :func:`math.hypot`, which Python
  computes itself.
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["dot", "mean_product", "rotate", "sin", "cos", "arcsin", "arccos", "arctan2", "hypot"]


def dot(a, b) -> np.ndarray:
    """``Σ a·b`` over the last axis (one value per row)."""
    return np.add.reduce(np.asarray(a) * np.asarray(b), axis=-1)


def mean_product(a, b) -> np.ndarray:
    """The mean of ``a·b`` over the last axis (one value per row)."""
    a = np.asarray(a)
    return dot(a, b) / a.shape[-1]


def rotate(v, r) -> np.ndarray:
    """``v @ r``: the row vectors ``v`` (``(..., 3)``) times the matrix ``r`` (``(3, 3)``)."""
    v = np.asarray(v)
    return np.add.reduce(v[..., :, None] * np.asarray(r), axis=-2)


def _elementwise(f, nin: int):
    ufunc = np.frompyfunc(f, nin, 1)

    def apply(*args):
        out = ufunc(*args)
        return out.astype(float) if isinstance(out, np.ndarray) else float(out)

    apply.__name__ = apply.__qualname__ = f.__name__
    apply.__doc__ = f"``math.{f.__name__}`` element by element (broadcasting as NumPy does); floats."
    return apply


sin = _elementwise(math.sin, 1)
cos = _elementwise(math.cos, 1)
arcsin = _elementwise(math.asin, 1)
arccos = _elementwise(math.acos, 1)
arctan2 = _elementwise(math.atan2, 2)
hypot = _elementwise(math.hypot, 2)
