"""The 19 optimisation parameters of the paper (Table 6) as a frozen ``Morphology``.

The names, units, initial values and search limits come from one file, ``data/parameters.csv``
(the paper's Table 2, converted to SI).  Two kinds of limits are kept apart:

* the **search limits** (``lower``/``upper``): the optimiser's box, from the paper.  Values outside
  them are valid — the initial structure itself lies outside for three parameters;
* the **physical validity** ranges (``valid_range``): what a buildable robot allows (positive
  lengths, the middle leg between the outer ones, ...).  Outside them ``Morphology`` raises a
  ``ValueError`` that names the parameter and the valid range.  Nothing is clipped.
"""

from __future__ import annotations

import csv
import functools
import math
from collections.abc import Iterable, Mapping
from dataclasses import dataclass, fields
from importlib import resources
from numbers import Real
from typing import Any

import numpy as np

from .constants import DEFAULT_CONSTANTS

__all__ = ["ParameterSpec", "PARAMETERS", "PARAMETER_NAMES", "Morphology", "paper_optimum", "paper_optimised",
           "widened_box", "TABLE7_COLUMNS", "PAPER_FINAL_COLUMN"]

_G = DEFAULT_CONSTANTS.geometry
_INF = math.inf


@dataclass(frozen=True)
class ParameterSpec:
    """One optimisation parameter: its search box (paper) and its physical validity range."""

    name: str
    unit: str
    initial: float
    lower: float
    upper: float
    group: str
    description: str
    #: Physical validity: (low, high, low_inclusive, high_inclusive).
    valid: tuple[float, float, bool, bool]
    #: Why the validity range is what it is.
    valid_reason: str

    def valid_range_text(self) -> str:
        lo, hi, lo_inc, hi_inc = self.valid
        left = "[" if lo_inc else "("
        right = "]" if hi_inc else ")"
        fmt = lambda v: "inf" if v == _INF else ("-inf" if v == -_INF else f"{v:g}")  # noqa: E731
        return f"{left}{fmt(lo)}, {fmt(hi)}{right} {self.unit}"

    def is_valid(self, value: float) -> bool:
        lo, hi, lo_inc, hi_inc = self.valid
        above = value >= lo if lo_inc else value > lo
        below = value <= hi if hi_inc else value < hi
        return above and below

    def check_bounds(self, low, high, what: str | None = None) -> tuple[float, float]:
        """Search limits ``(low, high)`` as floats: finite, ``low < high``, both physically valid; else a
        one-line ``ValueError`` (``what``: how the message names them, default ``bounds[name]``)."""
        what = what or f"bounds[{self.name!r}]"
        try:
            b_lo, b_hi = float(low), float(high)
        except (TypeError, ValueError, OverflowError):
            raise ValueError(f"{what} must be a pair of numbers (low, high), got ({low!r}, {high!r})") from None
        if isinstance(low, bool) or isinstance(high, bool) or not (
                math.isfinite(b_lo) and math.isfinite(b_hi) and b_lo < b_hi):
            raise ValueError(f"{what} = ({b_lo:g}, {b_hi:g}) must be finite with low < high")
        if not (self.is_valid(b_lo) and self.is_valid(b_hi)):
            raise ValueError(f"{what} = ({b_lo:g}, {b_hi:g}) reach outside the physically valid range of "
                             f"{self.name}, {self.valid_range_text()}")
        return b_lo, b_hi


# Physical validity per parameter: (low, high, low_inclusive, high_inclusive), reason.
_POSITIVE = (0.0, _INF, False, False)
_FEMUR = (2 * _G.segment_radius, _INF, False, False)
_FEMUR_WHY = f"the femur tube is longer than its {2 * _G.segment_radius:g} m diameter"
_TIBIA = (_G.foot_radius + _G.foot_travel, _INF, False, False)
_TIBIA_WHY = f"the tibia holds the {_G.foot_travel:g} m spring travel and the {_G.foot_radius:g} m foot"
_VALIDITY: dict[str, tuple[tuple[float, float, bool, bool], str]] = {
    "outer_leg_y_distance": (_POSITIVE, "a distance between two legs is positive"),
    "inner_leg_y_distance": (_POSITIVE, "a distance between two legs is positive"),
    "inner_coxa_x_offset": (
        (-_G.leg_span_x / 2, _G.leg_span_x / 2, False, False),
        "the middle legs sit between the front and rear legs (outer coxae at ±0.16 m)",
    ),
    "inner_coxa_z_offset": (
        (-_G.body_height_shell / 2, _G.body_height_shell / 2, True, True),
        "the middle coxa is mounted on the 0.05 m high body shell",
    ),
    "outer_femur_length": (_FEMUR, _FEMUR_WHY),
    "inner_femur_length": (_FEMUR, _FEMUR_WHY),
    "outer_tibia_length": (_TIBIA, _TIBIA_WHY),
    "inner_tibia_length": (_TIBIA, _TIBIA_WHY),
    "electronics_cog_x_offset": (
        (-(_G.body_length - _G.electronics_size[0]) / 2, (_G.body_length - _G.electronics_size[0]) / 2, True, True),
        "the 0.10 m electronics box stays within the 0.40 m body",
    ),
    "electronics_cog_z_offset": (
        (
            -(_G.body_height_shell / 2 + _G.electronics_size[2] / 2),
            _G.body_height_shell / 2 + _G.electronics_size[2] / 2,
            True,
            True,
        ),
        "the 0.05 m electronics box stays attached to the 0.05 m body shell (it may stick out, not float)",
    ),
    "foot_spring_stiffness": (_POSITIVE, "a spring constant is positive"),
    "foot_damping": ((0.0, _INF, True, False), "a damping coefficient is not negative"),
    "body_height": (
        (_G.body_height_shell / 2, _INF, False, False),
        "the 0.05 m high body shell must clear the ground",
    ),
    "trajectory_height": ((0.0, _INF, True, False), "a step height is not negative"),
    "trajectory_length": ((0.0, _INF, True, False), "a step length is not negative"),
    "outer_trajectory_x_offset": ((-_INF, _INF, False, False), "any finite offset"),
    "inner_trajectory_x_offset": ((-_INF, _INF, False, False), "any finite offset"),
    "outer_trajectory_y_offset": (_POSITIVE, "the feet stay on their own side of the centre line"),
    "inner_trajectory_y_offset": (_POSITIVE, "the feet stay on their own side of the centre line"),
}


def _load_parameters() -> tuple[ParameterSpec, ...]:
    text = resources.files(__package__).joinpath("data/parameters.csv").read_text()
    specs = []
    for row in csv.DictReader(text.splitlines()):
        valid, reason = _VALIDITY[row["name"]]
        specs.append(
            ParameterSpec(
                name=row["name"],
                unit=row["unit"],
                initial=float(row["initial"]),
                lower=float(row["lower"]),
                upper=float(row["upper"]),
                group=row["group"],
                description=row["paper_row"],
                valid=valid,
                valid_reason=reason,
            )
        )
    return tuple(specs)


#: The 19 parameters in their fixed vector order (the order of ``parameters.csv``).
PARAMETERS: tuple[ParameterSpec, ...] = _load_parameters()
PARAMETER_NAMES: tuple[str, ...] = tuple(p.name for p in PARAMETERS)
_SPEC = {p.name: p for p in PARAMETERS}
_INITIAL = {p.name: p.initial for p in PARAMETERS}


def _as_float(name: str, value: Any) -> float:
    if isinstance(value, bool) or not isinstance(value, (Real, np.floating, np.integer)):
        raise ValueError(
            f"morphology parameter {name!r} must be a real number, got {type(value).__name__} {value!r}; "
            f"valid range {_SPEC[name].valid_range_text()}"
        )
    try:
        v = float(value)
    except OverflowError:  # an int beyond the float range (about 1.8e308)
        raise ValueError(
            f"morphology parameter {name!r} is an integer of {len(str(abs(int(value))))} digits, too large "
            f"for a float (|value| < 1.8e308); "
            f"valid range {_SPEC[name].valid_range_text()}"
        ) from None
    if not math.isfinite(v):
        raise ValueError(
            f"morphology parameter {name!r} must be finite, got {v}; valid range {_SPEC[name].valid_range_text()}"
        )
    return v


@dataclass(frozen=True)
class Morphology:
    """A Szabad(ka)-III design: the 19 parameters of the paper's Table 6, SI units.

    Defaults are the paper's initial structure.  Construct from any subset of names
    (``Morphology(body_height=0.1)``), a mapping (``Morphology.from_mapping``), a vector in
    ``PARAMETER_NAMES`` order (``Morphology.from_vector``), or let :meth:`coerce` pick.
    """

    outer_leg_y_distance: float = _INITIAL["outer_leg_y_distance"]  #: [m] Y distance within the outer pairs
    inner_leg_y_distance: float = _INITIAL["inner_leg_y_distance"]  #: [m] Y distance within the inner pair
    inner_coxa_x_offset: float = _INITIAL["inner_coxa_x_offset"]  #: [m] middle coxa X position, + forward
    inner_coxa_z_offset: float = _INITIAL["inner_coxa_z_offset"]  #: [m] middle coxa Z position, + up
    outer_femur_length: float = _INITIAL["outer_femur_length"]  #: [m]
    inner_femur_length: float = _INITIAL["inner_femur_length"]  #: [m]
    outer_tibia_length: float = _INITIAL["outer_tibia_length"]  #: [m] knee axis to foot centre
    inner_tibia_length: float = _INITIAL["inner_tibia_length"]  #: [m] knee axis to foot centre
    electronics_cog_x_offset: float = _INITIAL["electronics_cog_x_offset"]  #: [m] + forward
    electronics_cog_z_offset: float = _INITIAL["electronics_cog_z_offset"]  #: [m] + up
    foot_spring_stiffness: float = _INITIAL["foot_spring_stiffness"]  #: [N/m]
    foot_damping: float = _INITIAL["foot_damping"]  #: [N·s/m]
    body_height: float = _INITIAL["body_height"]  #: [m] body centre above the ground
    trajectory_height: float = _INITIAL["trajectory_height"]  #: [m] swing lift
    trajectory_length: float = _INITIAL["trajectory_length"]  #: [m] stance stroke
    outer_trajectory_x_offset: float = _INITIAL["outer_trajectory_x_offset"]  #: [m] + away from the centre
    inner_trajectory_x_offset: float = _INITIAL["inner_trajectory_x_offset"]  #: [m] + forward
    outer_trajectory_y_offset: float = _INITIAL["outer_trajectory_y_offset"]  #: [m] from the centre line
    inner_trajectory_y_offset: float = _INITIAL["inner_trajectory_y_offset"]  #: [m] from the centre line

    def __post_init__(self) -> None:
        for f in fields(self):
            v = _as_float(f.name, getattr(self, f.name))
            spec = _SPEC[f.name]
            if not spec.is_valid(v):
                raise ValueError(
                    f"morphology parameter {f.name!r} = {v:g} {spec.unit} is not physically valid: "
                    f"valid range {spec.valid_range_text()} ({spec.valid_reason})"
                )
            object.__setattr__(self, f.name, v)

    # ------------------------------------------------------------------ constructors
    @classmethod
    def initial(cls) -> Morphology:
        """The paper's initial structure (Table 2, column "Initial Values")."""
        return cls()

    @classmethod
    def from_mapping(cls, values: Mapping[str, Any], base: Morphology | None = None) -> Morphology:
        """Any subset of parameter names; the others are taken from ``base`` (default: initial)."""
        if not isinstance(values, Mapping):
            raise TypeError(f"values must be a mapping of parameter names to values, got {type(values).__name__}")
        if base is not None and not isinstance(base, Morphology):
            raise TypeError(f"base must be a Morphology or None (the initial structure), got {type(base).__name__} "
                            f"{base!r:.60}")
        unknown = [k for k in values if k not in _SPEC]
        if unknown:
            raise ValueError(
                f"unknown morphology parameter(s) {', '.join(map(repr, unknown))}; "
                f"valid names: {', '.join(PARAMETER_NAMES)}"
            )
        merged = (base or cls()).to_dict()
        merged.update(values)
        return cls(**merged)

    @classmethod
    def from_vector(cls, vector: Iterable[float]) -> Morphology:
        """A vector of 19 values in ``PARAMETER_NAMES`` order."""
        # No conversion before the check: ``np.asarray(..., dtype=float)`` would turn "0.1" and True into numbers.
        try:
            arr = np.asarray(vector)
        except (TypeError, ValueError) as exc:
            raise ValueError(f"morphology vector must be 19 real numbers in PARAMETER_NAMES order: {exc}") from None
        if arr.shape != (len(PARAMETER_NAMES),):
            raise ValueError(
                f"morphology vector must have shape ({len(PARAMETER_NAMES)},) in PARAMETER_NAMES order, "
                f"got shape {arr.shape}"
            )
        if arr.dtype.kind not in "fiuO":
            raise ValueError(f"morphology vector must be 19 real numbers, got dtype {arr.dtype} "
                             f"(strings and booleans are not converted)")
        return cls(**dict(zip(PARAMETER_NAMES, arr.tolist())))  # each element checked by __post_init__

    @classmethod
    def coerce(cls, value: Morphology | Mapping[str, Any] | Iterable[float] | None) -> Morphology:
        """A ``Morphology``, a mapping of names (subset), a 19-vector, or ``None`` (initial)."""
        if value is None:
            return cls()
        if isinstance(value, Morphology):
            return value
        if isinstance(value, Mapping):
            return cls.from_mapping(value)
        if isinstance(value, (str, bytes)):
            raise ValueError(f"a morphology must be a Morphology, a mapping or a 19-vector, got the string {value!r}")
        return cls.from_vector(value)

    # ------------------------------------------------------------------ views
    def to_dict(self) -> dict[str, float]:
        return {name: getattr(self, name) for name in PARAMETER_NAMES}

    def to_vector(self) -> np.ndarray:
        return np.array([getattr(self, name) for name in PARAMETER_NAMES], dtype=float)

    def replace(self, **changes: float) -> Morphology:
        return Morphology.from_mapping(changes, base=self)

    def outside_search_limits(self) -> list[str]:
        """Names whose value lies outside the paper's search box (valid, but worth knowing)."""
        return [p.name for p in PARAMETERS if not (p.lower <= getattr(self, p.name) <= p.upper)]

    @staticmethod
    def spec(name: str) -> ParameterSpec:
        try:
            return _SPEC[name]
        except KeyError:
            raise ValueError(
                f"unknown morphology parameter {name!r}; valid names: {', '.join(PARAMETER_NAMES)}"
            ) from None


_dataclass_init = Morphology.__init__


@functools.wraps(_dataclass_init)
def _init(self, *args, **kwargs):
    # The generated __init__ raises a TypeError for an unknown keyword; the other entry points say ValueError.
    unknown = [k for k in kwargs if k not in _SPEC]
    if unknown:
        raise ValueError(
            f"unknown morphology parameter(s) {', '.join(map(repr, unknown))}; "
            f"valid names: {', '.join(PARAMETER_NAMES)}"
        )
    if len(args) > len(PARAMETER_NAMES):
        raise ValueError(f"Morphology takes at most {len(PARAMETER_NAMES)} values, got {len(args)}")
    _dataclass_init(self, *args, **kwargs)


Morphology.__init__ = _init


def widened_box(widen: float = 0.5) -> tuple[np.ndarray, np.ndarray]:
    """The search box widened by ``widen`` × its width on each side, cut to physical validity.

    Every point inside is a valid ``Morphology`` (open validity bounds keep a margin of 1e-6 of the width);
    used to test designs nobody has tried.
    """
    lo, hi = [], []
    for p in PARAMETERS:
        span = p.upper - p.lower
        vlo, vhi, lo_inc, hi_inc = p.valid
        eps = 1e-6 * span
        lo.append(max(p.lower - widen * span, vlo if lo_inc else vlo + eps))
        hi.append(min(p.upper + widen * span, vhi if hi_inc else vhi - eps))
    return np.array(lo), np.array(hi)


@functools.cache
def _table7() -> dict[str, dict[str, str]]:
    text = resources.files(__package__).joinpath("data/paper_table7.csv").read_text()
    return {r["name"]: r for r in csv.DictReader(text.splitlines())}


#: The paper's Table 7 columns (``data/paper_table7.csv``'s header): full-parameter runs and the two-step
#: strategy's steps, each with 80 × 30 and 120 × 40 particles × generations.
TABLE7_COLUMNS: tuple[str, ...] = tuple(c for c in next(iter(_table7().values())) if c != "name")
#: The paper's final structure: the second step of its two-step run with 120 particles × 40 generations.
PAPER_FINAL_COLUMN = "two_step_second_120x40"


def _check_column(column: str) -> None:
    if column not in TABLE7_COLUMNS:
        raise ValueError(f"unknown Table 7 column {column!r}; valid: {', '.join(TABLE7_COLUMNS)}")


def paper_optimised(column: str) -> tuple[str, ...]:
    """The parameters a column of the paper's Table 7 lists (those its run optimised), in ``PARAMETER_NAMES``
    order: all 19 for ``all_*``, step 1's 10 for ``two_step_first_*``, step 2's 11 (the 9 step 1 left and the
    two it carried over, body height and inner Y offset) for ``two_step_second_*``."""
    _check_column(column)
    rows = _table7()
    return tuple(n for n in PARAMETER_NAMES if rows[n][column] != "")


def paper_optimum(column: str = PAPER_FINAL_COLUMN) -> Morphology:
    """A parameter set of the paper's Table 7 (a column of :data:`TABLE7_COLUMNS`), filled the way the paper
    describes.

    ``all_80x30`` / ``all_120x40`` are complete.  A first-step column leaves unoptimised parameters
    at their initial values; a second-step column takes them from its first step.
    """
    _check_column(column)
    rows = _table7()

    def col(c: str) -> dict[str, float]:
        return {n: float(rows[n][c]) for n in PARAMETER_NAMES if rows[n][c] != ""}

    values = dict(_INITIAL)
    if column.startswith("two_step_second"):
        values.update(col(column.replace("second", "first")))
    values.update(col(column))
    return Morphology(**values)
