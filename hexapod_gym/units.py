"""Reading the project's files: values with units, and JSON/YAML mappings without duplicate keys.

A value in a file is a bare number (the field's SI unit), a string ``"95 mm"``, or a mapping
``{"value": 95, "unit": "mm"}``.  :func:`read_quantity` converts it to the SI unit the field expects, or
refuses it with a one-line ``ValueError`` naming the key and the units it accepts::

    >>> read_quantity("95 mm", "m", "body_height")
    0.095
    >>> read_quantity({"value": 19.6, "unit": "kN/m"}, "N/m", "foot_spring_stiffness")
    19600.0

The SI units and the units each accepts (multiplication may be written ``·``, ``*``, a space or nothing:
``N·s/m``, ``N*s/m``, ``Ns/m`` are one unit; ``Ω`` may be written ``ohm``):

==========================  ================================================================================
SI unit (dimension)         accepted
==========================  ================================================================================
``m`` (length)              m, cm, mm
``N/m`` (stiffness)         N/m, kN/m
``N·s/m`` (damping)         N·s/m, kN·s/m
``kg`` (mass)               kg, g
``kg/m`` (mass per length)  kg/m, g/m, g/mm
``rad`` (angle)             rad, deg
``deg`` (angle in degrees)  deg, rad
``s`` (time)                s, ms
``Hz`` (rate)               Hz, kHz
``V`` (voltage)             V, mV
``Ω`` (resistance)          Ω, mΩ
``J`` (energy)              J, kJ, Wh
``N·m`` (torque)            N·m, mN·m
``N·m/A`` (torque constant) N·m/A, mN·m/A
``V·s/rad`` (back-EMF)      V·s/rad, mV·s/rad
``kg·m²`` (inertia)         kg·m², g·cm²
``N·m·s/rad`` (viscous)     N·m·s/rad
``V/rad``, ``V/(rad·s)``    themselves (drive gains)
==========================  ================================================================================

A field without a dimension (a ratio, a count) takes a bare number only.  Numbers follow the command line's
rule (:func:`hexapod_gym._validate.parse_real`): decimal literals, finite; a bool is not a number.

Duplicate keys: :func:`load_json` and :func:`load_yaml` refuse a mapping that names a key twice (JSON's
``object_pairs_hook``; YAML: a ``SafeLoader`` whose mapping constructor checks), where the standard parsers
keep the last value silently.
"""

from __future__ import annotations

import json
import math
import numbers
import re

import yaml

from ._validate import REAL_LITERAL, parse_real

__all__ = ["UNITS", "SI_UNITS", "read_quantity", "unit_factor", "accepted_units", "load_json", "load_yaml",
           "DuplicateKeyError"]

#: SI unit → {accepted unit: factor to the SI unit}.  Unit names are compared after :func:`_canonical`.
UNITS: dict[str, dict[str, float]] = {
    "m": {"m": 1.0, "cm": 1e-2, "mm": 1e-3},
    "N/m": {"N/m": 1.0, "kN/m": 1e3},
    "N·s/m": {"N·s/m": 1.0, "kN·s/m": 1e3},
    "kg": {"kg": 1.0, "g": 1e-3},
    "kg/m": {"kg/m": 1.0, "g/m": 1e-3, "g/mm": 1.0},
    "rad": {"rad": 1.0, "deg": math.pi / 180.0},
    "deg": {"deg": 1.0, "rad": 180.0 / math.pi},
    "s": {"s": 1.0, "ms": 1e-3},
    "Hz": {"Hz": 1.0, "kHz": 1e3},
    "V": {"V": 1.0, "mV": 1e-3},
    "Ω": {"Ω": 1.0, "mΩ": 1e-3},
    "J": {"J": 1.0, "kJ": 1e3, "Wh": 3600.0},
    "N·m": {"N·m": 1.0, "mN·m": 1e-3},
    "N·m/A": {"N·m/A": 1.0, "mN·m/A": 1e-3},
    "V·s/rad": {"V·s/rad": 1.0, "mV·s/rad": 1e-3},
    "kg·m²": {"kg·m²": 1.0, "g·cm²": 1e-7},
    "N·m·s/rad": {"N·m·s/rad": 1.0},
    "V/rad": {"V/rad": 1.0},
    "V/(rad·s)": {"V/(rad·s)": 1.0},
}
SI_UNITS = tuple(UNITS)


def _canonical(unit: str) -> str:
    """A unit name with its multiplication signs dropped and its spellings unified (``N*s/m`` → ``Ns/m``)."""
    text = unit.strip().replace("ohm", "Ω").replace("Ohm", "Ω").replace("^2", "²")
    return re.sub(r"[·*⋅ ]", "", text)


_BY_CANONICAL = {si: {_canonical(u): f for u, f in accepted.items()} for si, accepted in UNITS.items()}


def accepted_units(si: str | None) -> str:
    """The units a field of SI unit ``si`` accepts, in words (for error messages)."""
    if not si:
        return "a bare number (the field has no unit)"
    return ", ".join(UNITS[si]) + f" (a bare number is {si})"


def unit_factor(unit: str, si: str | None, key: str) -> float:
    """The factor from ``unit`` to ``si``, or a ``ValueError`` naming ``key`` and the accepted units."""
    if si is not None and si not in UNITS:
        raise KeyError(f"no such SI unit {si!r}")  # a programming error, not a user's
    canon = _canonical(unit)
    if si and canon in _BY_CANONICAL[si]:
        return _BY_CANONICAL[si][canon]
    known = any(canon in table for table in _BY_CANONICAL.values())
    what = "is not a unit of this quantity" if known else "is not a known unit"
    raise ValueError(f"{key}: {unit!r} {what}; accepted: {accepted_units(si)}")


#: A number followed by an optional unit: "95 mm", "0.095", "19.6kN/m", "1e-3 m" (ASCII digits only).
#: The number is :data:`REAL_LITERAL`, the one rule for numbers written as text.
_QUANTITY = re.compile(rf"\s*(?P<number>{REAL_LITERAL.pattern})\s*(?P<unit>.*?)\s*", re.ASCII)


def _number(value, key: str) -> float:
    if isinstance(value, bool) or not isinstance(value, (numbers.Real, str)):
        raise ValueError(f"{key}: must be a number, got {type(value).__name__} {value!r}")
    if isinstance(value, str):
        return parse_real(key, value.strip())
    try:
        v = float(value)
    except OverflowError:
        raise ValueError(f"{key}: {value!r} is too large for a float") from None
    if not math.isfinite(v):
        raise ValueError(f"{key}: {value!r} is not finite")
    return v


def read_quantity(value, si: str | None, key: str) -> float:
    """``value`` (a number, ``"95 mm"`` or ``{"value": 95, "unit": "mm"}``) in the SI unit ``si`` (``None``:
    a quantity without a unit, bare numbers only); a one-line ``ValueError`` naming ``key`` otherwise."""
    unit = None
    if isinstance(value, dict):
        extra = sorted(set(value) - {"value", "unit"})
        if extra or "value" not in value:
            raise ValueError(f"{key}: a value with a unit is {{value: NUMBER, unit: UNIT}}, got keys "
                             f"{', '.join(map(repr, value)) or 'none'}")
        unit = value.get("unit")
        if not isinstance(unit, str):
            raise ValueError(f"{key}: unit must be a string such as {next(iter(UNITS.get(si, {'m': 1})))!r}, "
                             f"got {unit!r}")
        value = value["value"]
        if isinstance(value, str):
            raise ValueError(f"{key}: value must be a number when the unit is given apart, got {value!r}")
    elif isinstance(value, str):
        match = _QUANTITY.fullmatch(value)
        if match:  # otherwise the number rule below says what is wrong with the text
            value, unit = match["number"], match["unit"] or None
    v = _number(value, key)
    if unit is None:
        return v
    factor = unit_factor(unit, si, key)
    inverse = 1.0 / factor
    if factor < 1.0 and inverse == round(inverse):  # mm, g, ms: divide by the whole number (correctly rounded)
        return v / round(inverse)
    return v * factor


# ---------------------------------------------------------------------------------------------- files
class DuplicateKeyError(ValueError):
    """A mapping in a file names the same key twice."""


def _pairs_without_duplicates(pairs):
    out = {}
    for k, v in pairs:
        if k in out:
            raise DuplicateKeyError(f"duplicate key {k!r} (each key may appear once in a mapping)")
        out[k] = v
    return out


def load_json(text: str):
    """``json.loads`` that refuses a duplicate key (:class:`DuplicateKeyError`) and the non-standard
    constants ``NaN``, ``Infinity``."""
    def constant(name):
        raise ValueError(f"{name} is not a JSON number (write a finite decimal)")

    return json.loads(text, object_pairs_hook=_pairs_without_duplicates, parse_constant=constant)


class _StrictLoader(yaml.SafeLoader):
    """PyYAML's safe loader whose mappings refuse a key given twice."""

    def construct_mapping(self, node, deep=False):
        if isinstance(node, yaml.MappingNode):
            seen = set()
            for key_node, _ in node.value:  # the keys written here (a merged "<<" mapping may be overridden)
                if key_node.tag == "tag:yaml.org,2002:merge":
                    continue
                key = self.construct_object(key_node, deep=deep)
                try:
                    duplicate = key in seen
                except TypeError:  # an unhashable key: the base class reports it
                    break
                if duplicate:
                    raise DuplicateKeyError(f"duplicate key {key!r} on line {key_node.start_mark.line + 1} (each key "
                                            f"may appear once in a mapping)")
                seen.add(key)
        return super().construct_mapping(node, deep=deep)



def load_yaml(text: str):
    """``yaml.safe_load`` that refuses a duplicate key (:class:`DuplicateKeyError`)."""
    return yaml.load(text, Loader=_StrictLoader)  # noqa: S506 - a SafeLoader subclass
