"""Many bodies, one policy: the morphology as an observation, body samplers and the fixed train/test body sets.

* :func:`normalised_morphology`: the 19 parameters mapped linearly from the paper's search box
  ``[lower, upper]`` (``data/parameters.csv``) to ``[-1, 1]`` (``lower`` → −1, ``upper`` → +1).  A value outside
  the box maps outside ``[-1, 1]``: the initial structure does for three parameters (its spring stiffness,
  stroke and outer foot offset lie outside the box), and nothing is clipped.
* :func:`morphology_sampler`: a body per reset, drawn from the env's ``np_random``: ``"uniform"`` over the
  search box, ``"near-initial"`` uniform within ±10 % of each box width around the initial structure, or any
  callable ``(np_random) -> morphology``.
* :func:`body_set`: the fixed ``"train"`` (100) and ``"test"`` (20) bodies, uniform over the search box from
  their own seeds, with a ``walks`` column measured with the built-in gait (``benchmarks/rl_body_sets.py`` makes
  the files; :func:`walk_record` is the measurement).
"""

from __future__ import annotations

import csv
from collections.abc import Callable
from importlib import resources

import numpy as np

from ..morphology import PARAMETER_NAMES, PARAMETERS, Morphology

__all__ = ["SAMPLERS", "BODY_SETS", "search_box", "normalised_morphology", "morphology_sampler", "body_set",
           "draw_body_set", "walk_record"]

#: the named body distributions of ``morphology_sampler=``
SAMPLERS = ("uniform", "near-initial")
#: the shipped body sets: name → (number of bodies, seed of their draw)
BODY_SETS = {"train": (100, 20260), "test": (20, 20261)}
NEAR_INITIAL_FRACTION = 0.1  # "near-initial": ± this fraction of each parameter's box width


def search_box() -> tuple[np.ndarray, np.ndarray]:
    """The paper's search box ``(lower, upper)`` in ``PARAMETER_NAMES`` order."""
    return np.array([p.lower for p in PARAMETERS]), np.array([p.upper for p in PARAMETERS])


def normalised_morphology(morphology) -> np.ndarray:
    """The 19 parameters mapped from the search box to ``[-1, 1]`` (module docstring)."""
    lo, hi = search_box()
    return 2.0 * (Morphology.coerce(morphology).to_vector() - lo) / (hi - lo) - 1.0


def _uniform(np_random: np.random.Generator) -> Morphology:
    lo, hi = search_box()
    return Morphology.from_vector(np_random.uniform(lo, hi))


def _near_initial(np_random: np.random.Generator) -> Morphology:
    lo, hi = search_box()
    half = NEAR_INITIAL_FRACTION * (hi - lo)
    centre = Morphology.initial().to_vector()
    return Morphology.from_vector(np_random.uniform(centre - half, centre + half))


def morphology_sampler(sampler) -> Callable[[np.random.Generator], Morphology] | None:
    """``None``, a name of :data:`SAMPLERS` or a callable ``(np_random) -> morphology``, as a callable (or None)."""
    if sampler is None:
        return None
    if isinstance(sampler, str):
        if sampler not in SAMPLERS:
            raise ValueError(f"morphology_sampler {sampler!r} is unknown; valid: {', '.join(map(repr, SAMPLERS))} "
                             f"or a callable (np_random) -> morphology")
        return _uniform if sampler == "uniform" else _near_initial
    if not callable(sampler):
        raise ValueError(f"morphology_sampler must be None, one of {', '.join(map(repr, SAMPLERS))} or a callable "
                         f"(np_random) -> morphology, got {type(sampler).__name__}")
    return sampler


def draw_body_set(name: str) -> list[Morphology]:
    """The bodies of set ``name`` as drawn from its seed (:data:`BODY_SETS`): uniform over the search box."""
    if name not in BODY_SETS:
        raise ValueError(f"body set {name!r} is unknown; valid: {', '.join(map(repr, BODY_SETS))}")
    n, seed = BODY_SETS[name]
    rng = np.random.default_rng(seed)
    return [_uniform(rng) for _ in range(n)]


def walk_record(morphology) -> dict:
    """Whether the built-in gait walks ``morphology`` on flat ground, measured: one episode of
    ``Szabadka3-Flat-v0`` with one measured cycle and the zero action.  ``walks`` is False when the run fell,
    diverged, made no progress, commanded a foot out of reach (``ik_failure``) or had a drive at its voltage limit
    for more than ``diagnostics.MAX_SATURATED`` of the window (the premise an optimised design must hold)."""
    from ..diagnostics import MAX_SATURATED, saturated_fraction
    from ..rollout import rollout

    ret, info = rollout("Szabadka3-Flat-v0", Morphology.coerce(morphology), measured_cycles=1, keep_trace=True)
    flags = set(info["flags"])
    sat = saturated_fraction(info["trace"])
    walks = not (flags & {"fall", "diverged", "no_progress", "ik_failure"}) and sat <= MAX_SATURATED
    return {"flat_return": ret, "flags": ";".join(info["flags"]), "saturated_fraction": sat, "walks": walks}


def _path(name: str):
    return resources.files(__package__).parent.joinpath(f"data/rl_bodies_{name}.csv")


def body_set(name: str, *, walking_only: bool = False) -> list[Morphology]:
    """The shipped body set ``"train"`` or ``"test"`` (``walking_only``: only those whose ``walks`` is true)."""
    if name not in BODY_SETS:
        raise ValueError(f"body set {name!r} is unknown; valid: {', '.join(map(repr, BODY_SETS))}")
    rows = list(csv.DictReader(_path(name).read_text().splitlines()))
    return [Morphology(**{k: float(r[k]) for k in PARAMETER_NAMES}) for r in rows
            if not walking_only or r["walks"] == "True"]


def body_set_rows(name: str) -> list[dict]:
    """The shipped set's rows as written (the parameters, ``walks`` and its measurements)."""
    if name not in BODY_SETS:
        raise ValueError(f"body set {name!r} is unknown; valid: {', '.join(map(repr, BODY_SETS))}")
    return list(csv.DictReader(_path(name).read_text().splitlines()))
