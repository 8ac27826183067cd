"""Reading morphologies from the command line and from files (JSON or YAML)."""

from __future__ import annotations

import json
import math
from pathlib import Path

from .morphology import Morphology, paper_optimum

__all__ = ["load_morphology_file", "parse_assignments", "resolve_morphology"]


def load_morphology_file(path) -> Morphology:
    """A morphology from a JSON or YAML file.

    Accepted contents: a mapping ``name → value`` (any subset; the rest initial), or a run's
    ``summary.json`` (its ``best_parameters``, where each entry is a value or ``{"value": v, "unit": u}``).
    """
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"morphology file {str(p)!r} does not exist")
    try:
        text = p.read_text(encoding="utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"morphology file {str(p)!r} is not a text file (JSON or YAML, UTF-8)") from None
    try:
        if p.suffix.lower() in (".yaml", ".yml"):
            import yaml

            data = yaml.safe_load(text)
        else:
            data = json.loads(text)
    except Exception as exc:  # a malformed file, whatever the parser's exception
        raise ValueError(f"morphology file {str(p)!r} is not valid {p.suffix.lstrip('.').upper() or 'JSON'}: "
                         f"{str(exc).splitlines()[0]}") from None
    if isinstance(data, dict) and "best_parameters" in data:
        data = data["best_parameters"]
    if not isinstance(data, dict):
        raise ValueError(f"morphology file {str(p)!r} must hold a mapping of parameter names to values")
    values = {}
    for k, v in data.items():
        if isinstance(v, dict) and "value" in v:
            v = v["value"]
        values[k] = v
    return Morphology.from_mapping(values)


def parse_assignments(items) -> dict[str, float]:
    """``["body_height=0.1", ...]`` → ``{"body_height": 0.1}`` (values must be real numbers)."""
    out = {}
    for item in items or ():
        if "=" not in item:
            raise ValueError(f"--set expects name=value, got {item!r}")
        name, _, raw = item.partition("=")
        try:
            value = float(raw)
        except ValueError:
            raise ValueError(f"--set {name.strip()}: {raw!r} is not a number") from None
        if not math.isfinite(value):
            raise ValueError(f"--set {name.strip()}: {raw!r} is not finite")
        out[name.strip()] = value
    return out


def resolve_morphology(*, initial: bool = False, paper: str | None = None, file=None, assignments=()) -> Morphology:
    """The base (initial, a Table 7 column, or a file), then ``--set`` overrides."""
    chosen = sum(bool(x) for x in (initial, paper, file))
    if chosen > 1:
        raise ValueError("choose one of --initial, --paper-optimum and --file")
    base = paper_optimum(paper) if paper else (load_morphology_file(file) if file else Morphology())
    return Morphology.from_mapping(parse_assignments(assignments), base=base)
