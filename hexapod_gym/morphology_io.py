"""Reading morphologies from the command line and from files (JSON or YAML)."""

from __future__ import annotations

from pathlib import Path

from ._validate import parse_real
from .morphology import Morphology, paper_optimum
from .units import UNITS, load_json, load_yaml, read_quantity

__all__ = ["load_morphology_file", "parse_assignments", "resolve_morphology", "search_box_notes"]

#: The file formats a morphology can be read from (by suffix; no suffix: JSON).
_FORMATS = {".json": "JSON", ".yaml": "YAML", ".yml": "YAML", "": "JSON"}


def load_morphology_file(path) -> Morphology:
    """A morphology from a JSON or YAML file.

    Accepted contents: a mapping ``name → value`` (any subset; the rest initial), or a run's
    ``summary.json`` (its ``best_parameters``).  Each value is a number in the parameter's SI unit, or carries
    its unit (``"95 mm"``, ``{"value": 95, "unit": "mm"}``: :func:`hexapod_gym.units.read_quantity`); an unknown
    name, an unknown or wrong unit and a duplicate key are one-line errors.
    """
    p = Path(path)
    fmt = _FORMATS.get(p.suffix.lower())
    if fmt is None:
        raise ValueError(f"morphology file {str(p)!r}: {p.suffix.lstrip('.').upper()} is not supported; use JSON "
                         f"(.json) or YAML (.yaml, .yml)")
    if not p.exists():
        raise FileNotFoundError(f"morphology file {str(p)!r} does not exist")
    if p.is_dir():
        raise ValueError(f"morphology file {str(p)!r} is a directory, not a JSON or YAML file")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"morphology file {str(p)!r} is not a text file (JSON or YAML, UTF-8)") from None
    try:
        data = load_yaml(text) if fmt == "YAML" else load_json(text)
    except Exception as exc:  # a malformed file or a duplicate key, whatever the parser's exception
        raise ValueError(f"morphology file {str(p)!r} is not valid {fmt}: "
                         f"{str(exc).splitlines()[0]}") from None
    if isinstance(data, dict) and "best_parameters" in data:
        data = data["best_parameters"]
    if not isinstance(data, dict):
        raise ValueError(f"morphology file {str(p)!r} must hold a mapping of parameter names to values")
    where = f"morphology file {str(p)!r}"
    values = {}
    for k, v in data.items():
        try:
            unit = parameter_unit(k)  # an unknown name: the morphology's error, naming the valid ones
        except ValueError as exc:
            raise ValueError(f"{where}: {exc}") from None
        # a value with a unit is converted; a bare number goes to the morphology's own checks as it is
        values[k] = read_quantity(v, unit, f"{where}: {k}") if isinstance(v, (str, dict)) else v
    return Morphology.from_mapping(values)


def parameter_unit(name: str) -> str:
    """The SI unit of a morphology parameter as :data:`hexapod_gym.units.UNITS` spells it (``N*s/m`` → ``N·s/m``)."""
    unit = Morphology.spec(name).unit
    return next(si for si in UNITS if si.replace("·", "*") == unit or si == unit)


def parse_assignments(items) -> dict[str, float]:
    """``["body_height=0.1", ...]`` → ``{"body_height": 0.1}`` (values must be real numbers)."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"--set expects name=value, got {item!r}")
        name, _, raw = item.partition("=")
        out[name.strip()] = parse_real(f"--set {name.strip()}", raw)
    return out


def search_box_notes(morphology: Morphology, names) -> list[str]:
    """One line per parameter in ``names`` whose value lies outside the paper's search box (valid, but a
    region the paper's optimisation never explored)."""
    notes = []
    for name in dict.fromkeys(names):
        spec = Morphology.spec(name)
        v = getattr(morphology, name)
        if not spec.lower <= v <= spec.upper:
            notes.append(f"note: {name} = {v:g} {spec.unit} lies outside the paper's search box "
                         f"[{spec.lower:g}, {spec.upper:g}] {spec.unit} (physically valid, evaluated as given)")
    return notes


def resolve_morphology(*, initial: bool = False, paper: str | None = None, file=None, assignments=(),
                       base: Morphology | None = None) -> Morphology:
    """The base (initial, a Table 7 column, or a file; none of them: ``base``, default the initial structure),
    then ``--set`` overrides."""
    chosen = sum((bool(initial), paper is not None, file is not None))
    if chosen > 1:
        raise ValueError("choose one of --initial, --paper-optimum and --file")
    # an empty column or path is a mistake to report, never a silent fall-back to the initial structure
    base = paper_optimum(paper) if paper is not None else (
        load_morphology_file(file) if file is not None else (Morphology() if initial or base is None else base))
    return Morphology.from_mapping(parse_assignments(assignments), base=base)
