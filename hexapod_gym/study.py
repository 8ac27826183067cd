"""A design study as one file: the robot's constants, the search space, the scenarios and the evaluation.

``hexapod-gym study init > study.yaml`` writes the paper's study, every value commented with its source;
edit it and give it to ``optimize``, ``pareto``, ``evaluate``, ``validate``, ``render`` or ``export`` with
``--study study.yaml``.  The file (YAML, or JSON by its ``.json`` suffix) is a mapping of these sections,
each optional (an absent section or key is the paper's value):

``name``, ``description``
    Free text naming the study (default name: the file's stem).
``constants``
    Any field of :class:`~hexapod_gym.constants.PhysicalConstants`, nested by its sub-dataclasses
    (``motor``, ``battery``, ``friction``, ``drive``, ``masses``, ``geometry``, ``joint_limits``, ``walking``,
    ``simulation``) and named as there: ``constants: {motor: {gear_ratio: 100}}``.
``search``
    One entry per optimisation parameter (the 19 of ``parameters.csv``): ``{start: …, lower: …, upper: …}``
    for a free parameter (its starting value and search limits; each defaults to the paper's), or
    ``{fixed: …}`` for one held at that value.  The starting design (``start`` and ``fixed`` values, the
    initial structure where absent) is also the design the fitness is normalised by (paper Eq. 12: the
    initial structure), simulated with the study's own constants.
``scenarios``
    The weighted scenario set (Eq. 13), a list: ``{name: flat, weight: 2}`` for a catalogue scenario
    (``hexapod-gym scenarios``), or ``{slope_deg: …, payload_kg: …, friction: …, gait: …, weight: …}``.
    A scenario without ``friction`` stands on ``constants.friction.foot_ground``.  Default: the paper's set.
``evaluation``
    The fields of :class:`~hexapod_gym.fitness.EvaluationSettings` but its constants: ``weights``
    (objective → weight, Eq. 11), ``torque_units``, ``rotation_reference``, ``measured_cycles``, ….

A value with a unit is a string ``"95 mm"`` or a mapping ``{value: 95, unit: mm}`` (:mod:`hexapod_gym.units`
lists the units); a bare number is the field's SI unit, the one ``study init`` writes.  Every key is
checked: an unknown key, a duplicate key, a wrong unit, a wrong type or a value out of its valid range (each
dataclass's own checks: ``Morphology``, ``Scenario``, ``EvaluationSettings``, the constants') is a one-line
``ValueError`` naming the key; nothing is ignored.
"""

from __future__ import annotations

import ast
import functools
import hashlib
import inspect
import json
import textwrap
from dataclasses import dataclass, field, fields, replace
from pathlib import Path

from . import constants as _constants
from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .fitness import EvaluationSettings
from .morphology import PARAMETER_NAMES, PARAMETERS, Morphology
from .morphology_io import parameter_unit
from .scenario import Scenario
from .scenarios import PAPER_SET, WeightedScenario, as_weighted_scenarios
from .units import SI_UNITS, load_json, load_yaml, read_quantity

__all__ = ["Study", "load_study", "parse_study", "default_study", "study_init_text", "attribute_comments",
           "STUDY_SECTIONS"]

#: The top-level keys of a study file.
STUDY_SECTIONS = ("name", "description", "constants", "search", "scenarios", "evaluation")
#: The keys of one ``search`` entry.
_SEARCH_KEYS = ("start", "lower", "upper", "fixed")
#: The keys of one ``scenarios`` entry.
_SCENARIO_KEYS = ("name", "slope_deg", "payload_kg", "friction", "gait", "weight")
#: Units of the scenario keys (Scenario's fields are in degrees and kilograms).
_SCENARIO_UNITS = {"slope_deg": "deg", "payload_kg": "kg", "friction": None, "weight": None}
#: Tuples whose elements have different units (the others: the field's unit for every element).
_ELEMENT_UNITS = {("friction", "ground_solref"): ("s", None)}
#: The EvaluationSettings fields a study does not set (they come from its other sections).
_NOT_EVALUATION = ("constants", "reference_design")


# ---------------------------------------------------------------------------------------------- sources
@functools.cache
def attribute_comments(obj) -> dict[str, str]:
    """The ``#:`` comment above each annotated attribute of the class or module ``obj`` (the attribute's
    documented source), by name: the one place the texts ``study init`` writes come from."""
    source = textwrap.dedent(inspect.getsource(obj))
    body = source.splitlines()
    tree = ast.parse(source)
    nodes = tree.body if inspect.ismodule(obj) else tree.body[0].body
    out = {}
    for node in nodes:
        if isinstance(node, ast.AnnAssign) and isinstance(node.target, ast.Name):
            i, block = node.lineno - 2, []
            while i >= 0 and body[i].strip().startswith("#:"):
                block.insert(0, body[i].strip()[2:].strip())
                i -= 1
            out[node.target.id] = " ".join(block)
    return out


def _unit_of(comment: str) -> str | None:
    """The SI unit a comment names first in brackets (``"Torque constant Kt [N·m/A] …"`` → ``"N·m/A"``);
    ``None`` where it names none (a ratio, a count, a name)."""
    start = comment.find("[")
    if start < 0:
        return None
    inside = comment[start + 1:comment.find("]", start)]
    for si in sorted(SI_UNITS, key=len, reverse=True):  # "V·s/rad of motor angle" → "V·s/rad"
        if inside == si or inside.startswith(si + " "):
            return si
    return None


@dataclass(frozen=True)
class _Field:
    """One settable value of a study: where it lives, its type, SI unit and source text."""

    section: str  # constants' sub-dataclass, or "evaluation"
    name: str
    kind: str  # the annotation: "float", "int", "str", "tuple[float, float]", "float | None", ...
    unit: str | None
    comment: str

    def read(self, value, key: str):
        optional = self.kind.endswith("| None")
        kind = self.kind.removesuffix(" | None")
        if value is None:
            if optional:
                return None
            raise ValueError(f"{key}: must be given a value ({self._what()}), got null")
        if kind == "str":
            if not isinstance(value, str):
                raise ValueError(f"{key}: must be a string, got {type(value).__name__} {value!r}")
            return value
        if kind == "int":
            if isinstance(value, bool) or not isinstance(value, int):
                raise ValueError(f"{key}: must be an integer, got {type(value).__name__} {value!r}")
            return value
        if kind == "float":
            return read_quantity(value, self.unit, key)
        if kind.startswith("tuple[float"):
            n = kind.count("float")
            if not isinstance(value, list) or len(value) != n:
                raise ValueError(f"{key}: must be a list of {n} numbers, got {value!r}")
            units = _ELEMENT_UNITS.get((self.section, self.name), (self.unit,) * n)
            return tuple(read_quantity(v, u, f"{key}[{i}]") for i, (v, u) in enumerate(zip(value, units)))
        raise TypeError(f"no reader for {key} of type {self.kind}")  # a new kind of field: extend this reader

    def _what(self) -> str:
        return f"a {self.kind}" + (f" in {self.unit}" if self.unit else "")

    def text(self, value) -> str:
        """``value`` as ``study init`` writes it (exact: ``repr`` of each float, with the SI unit)."""
        if value is None:
            return "null"
        if isinstance(value, str):
            return json.dumps(value, ensure_ascii=False)
        if isinstance(value, tuple):
            units = _ELEMENT_UNITS.get((self.section, self.name), (self.unit,) * len(value))
            return "[" + ", ".join(_quantity_text(v, u) for v, u in zip(value, units)) + "]"
        if isinstance(value, int) and not isinstance(value, bool) and self.kind.startswith("int"):
            return str(value)
        return _quantity_text(value, self.unit)


def _quantity_text(value: float, unit: str | None) -> str:
    return repr(float(value)) + (f" {unit}" if unit else "")


def _fields_of(cls, section: str) -> tuple[_Field, ...]:
    comments = attribute_comments(cls)
    out = []
    for f in fields(cls):
        comment = comments.get(f.name, "")
        out.append(_Field(section, f.name, str(f.type), _unit_of(comment), comment))
    return tuple(out)


@functools.cache
def _constant_sections() -> dict[str, tuple[type, tuple[_Field, ...]]]:
    classes = {f.name: getattr(_constants, str(f.type)) for f in fields(PhysicalConstants)}
    return {name: (cls, _fields_of(cls, name)) for name, cls in classes.items()}


@functools.cache
def _evaluation_fields() -> tuple[_Field, ...]:
    return tuple(f for f in _fields_of(EvaluationSettings, "evaluation") if f.name not in _NOT_EVALUATION)


# ---------------------------------------------------------------------------------------------- the study
@dataclass(frozen=True)
class Study:
    """A design study (module docstring), every value checked and in SI units.

    ``free``: the optimised parameters in ``PARAMETER_NAMES`` order; ``bounds``: their search limits;
    ``start``: the starting design (all 19: the free parameters' starting values and the fixed ones'
    values), which also normalises the fitness; ``settings``: the evaluation settings with the study's
    constants and (where it is not the initial structure) its starting design as ``reference_design``.
    ``source``/``text``/``sha256``: the file it was read from, its text and the SHA-256 of its bytes.
    """

    constants: PhysicalConstants = DEFAULT_CONSTANTS
    free: tuple[str, ...] = PARAMETER_NAMES
    bounds: tuple[tuple[str, tuple[float, float]], ...] = tuple((p.name, (p.lower, p.upper)) for p in PARAMETERS)
    start: Morphology = field(default_factory=Morphology)
    scenarios: tuple[WeightedScenario, ...] = PAPER_SET
    settings: EvaluationSettings = field(default_factory=EvaluationSettings)
    name: str = "paper"
    description: str = ""
    source: str | None = None
    text: str | None = None
    sha256: str | None = None

    @property
    def bounds_map(self) -> dict[str, tuple[float, float]]:
        return dict(self.bounds)

    def problem_kwargs(self) -> dict:
        """The arguments of ``HexapodProblem(**kwargs)`` (and of the multi-objective problem) for this study."""
        return dict(scenarios=self.scenarios, settings=self.settings, parameters=self.free,
                    fixed=self.start.to_dict(), bounds=self.bounds_map)

    def values(self) -> dict:
        """Every value by its dotted key (``constants.motor.gear_ratio``, ``search.body_height.upper``, …)."""
        out = {}
        for section, (_, flds) in _constant_sections().items():
            sub = getattr(self.constants, section)
            for f in flds:
                out[f"constants.{section}.{f.name}"] = getattr(sub, f.name)
        bounds = self.bounds_map
        for name in PARAMETER_NAMES:
            value = getattr(self.start, name)
            out[f"search.{name}"] = ({"start": value, "lower": bounds[name][0], "upper": bounds[name][1]}
                                     if name in bounds else {"fixed": value})
        out["scenarios"] = [_scenario_record(ws) for ws in self.scenarios]
        for f in _evaluation_fields():
            value = getattr(self.settings, f.name)
            out[f"evaluation.{f.name}"] = dict(value) if f.name == "weights" else value
        return out

    def differences(self) -> dict[str, dict]:
        """The values that differ from the paper's study: ``{key: {"value": v, "default": d}}`` (a search entry
        by its own key, ``search.body_height.upper``, or whole where a parameter is fixed in one and free in
        the other, ``search.foot_damping``)."""
        out, values = {}, self.values()
        for key, paper in default_study().values().items():
            mine = values[key]
            if isinstance(mine, dict) and isinstance(paper, dict) and mine.keys() == paper.keys():
                out.update({f"{key}.{k}": {"value": v, "default": paper[k]} for k, v in mine.items()
                            if v != paper[k]})
            elif mine != paper:
                out[key] = {"value": _plain(mine), "default": _plain(paper)}
        return out

    def on_ground(self, scenarios) -> tuple[WeightedScenario, ...]:
        """``scenarios`` (anything :func:`~hexapod_gym.scenarios.as_weighted_scenarios` takes) with each one that
        stands on the default foot-ground friction moved to the study's ``constants.friction.foot_ground``."""
        return tuple(WeightedScenario(ws.name, _on_ground(ws.scenario, self.constants), ws.weight)
                     for ws in as_weighted_scenarios(scenarios))

    def record(self) -> dict:
        """What a run directory or an export records of the study: its file, hash and differences."""
        return {"name": self.name, "source": self.source, "sha256": self.sha256, "differs": self.differences()}


def _on_ground(scenario: Scenario, constants: PhysicalConstants) -> Scenario:
    """``scenario`` on the constants' foot-ground friction if it stands on the default one."""
    if scenario.friction == DEFAULT_CONSTANTS.friction.foot_ground != constants.friction.foot_ground:
        return replace(scenario, friction=constants.friction.foot_ground)
    return scenario


def _plain(value):
    return list(value) if isinstance(value, tuple) else value


def _scenario_record(ws: WeightedScenario) -> dict:
    s = ws.scenario
    return {"name": ws.name, "slope_deg": s.slope_deg, "payload_kg": s.payload_kg, "friction": s.friction,
            "gait": s.gait, "weight": ws.weight}


@functools.cache
def default_study() -> Study:
    """The paper's study (what ``study init`` writes)."""
    return Study()


# ---------------------------------------------------------------------------------------------- reading
def load_study(path) -> Study:
    """The study in the file ``path`` (YAML; JSON by a ``.json`` suffix), checked; a one-line ``ValueError``
    naming the file and the key (``OSError`` for a file that cannot be read)."""
    p = Path(path)
    if not p.exists():
        raise FileNotFoundError(f"study file {str(p)!r} does not exist")
    if p.is_dir():
        raise ValueError(f"study file {str(p)!r} is a directory, not a YAML file")
    raw = p.read_bytes()
    try:
        text = raw.decode("utf-8")
    except UnicodeDecodeError:
        raise ValueError(f"study file {str(p)!r} is not a UTF-8 text file") from None
    fmt = "JSON" if p.suffix.lower() == ".json" else "YAML"
    try:
        data = load_json(text) if fmt == "JSON" else load_yaml(text)
    except Exception as exc:  # a malformed file or a duplicate key, whatever the parser's exception
        raise ValueError(f"study file {str(p)!r} is not valid {fmt}: {str(exc).splitlines()[0]}") from None
    try:
        study = parse_study(data)
    except ValueError as exc:
        raise ValueError(f"study file {str(p)!r}: {exc}") from None
    return replace(study, name=study.name or p.stem, source=str(p), text=text, sha256=hashlib.sha256(raw).hexdigest())


def _mapping(value, key: str, allowed) -> dict:
    if not isinstance(value, dict):
        raise ValueError(f"{key}: must be a mapping, got {type(value).__name__} {value!r:.60}")
    unknown = [k for k in value if k not in allowed]
    if unknown:
        raise ValueError(f"{key}.{unknown[0]}: unknown key; valid: {', '.join(map(str, allowed))}")
    return value


def parse_study(data) -> Study:
    """A :class:`Study` from the parsed contents of a study file (a mapping); ``ValueError`` naming the key."""
    if data is None:
        raise ValueError("the file is empty; a study is a mapping of sections (start from `hexapod-gym study init`)")
    if not isinstance(data, dict):
        raise ValueError(f"a study is a mapping of sections ({', '.join(STUDY_SECTIONS)}), got "
                         f"{type(data).__name__} {data!r:.60}")
    unknown = [k for k in data if k not in STUDY_SECTIONS]
    if unknown:
        raise ValueError(f"{unknown[0]}: unknown key; valid sections: {', '.join(STUDY_SECTIONS)}")
    texts = {}
    for key in ("name", "description"):
        value = data.get(key, "")
        if not isinstance(value, str):
            raise ValueError(f"{key}: must be a string, got {type(value).__name__} {value!r}")
        texts[key] = value
    constants = _parse_constants(data.get("constants", {}))
    free, bounds, start = _parse_search(data.get("search", {}))
    scenarios = _parse_scenarios(data.get("scenarios"), constants)
    settings = _parse_evaluation(data.get("evaluation", {}), constants, start)
    return Study(constants=constants, free=free, bounds=bounds, start=start, scenarios=scenarios, settings=settings,
                 **texts)


def _parse_constants(data) -> PhysicalConstants:
    sections = _constant_sections()
    _mapping(data, "constants", sections)
    parts = {}
    for section, values in data.items():
        cls, flds = sections[section]
        by_name = {f.name: f for f in flds}
        _mapping(values, f"constants.{section}", by_name)
        read = {k: by_name[k].read(v, f"constants.{section}.{k}") for k, v in values.items()}
        try:
            parts[section] = replace(getattr(DEFAULT_CONSTANTS, section), **read)
        except ValueError as exc:  # the dataclass's own check
            raise ValueError(f"constants.{section}: {str(exc).splitlines()[0]}") from None
    return replace(DEFAULT_CONSTANTS, **parts) if parts else DEFAULT_CONSTANTS


def _parse_search(data):
    _mapping(data, "search", PARAMETER_NAMES)
    free, bounds, start = [], [], {}
    for name in PARAMETER_NAMES:
        spec = Morphology.spec(name)
        entry = _mapping(data.get(name, {}), f"search.{name}", _SEARCH_KEYS)
        unit = parameter_unit(name)
        values = {k: read_quantity(v, unit, f"search.{name}.{k}") for k, v in entry.items()}
        if "fixed" in values:
            if len(values) > 1:
                raise ValueError(f"search.{name}: give either fixed (a parameter held at a value) or start/lower/"
                                 f"upper (a free parameter), not both")
            start[name] = values["fixed"]
            continue
        lo, hi = values.get("lower", spec.lower), values.get("upper", spec.upper)
        try:
            spec.check_bounds(lo, hi)
        except ValueError as exc:
            raise ValueError(f"search.{name}: {exc}") from None
        free.append(name)
        bounds.append((name, (lo, hi)))
        start[name] = values.get("start", spec.initial)
    if not free:
        raise ValueError("search: every parameter is fixed; a study optimises at least one (give it start/lower/upper)")
    try:
        design = Morphology(**start)
    except ValueError as exc:  # the morphology's own validity ranges; name the file's key
        name = next((n for n in PARAMETER_NAMES if f"'{n}'" in str(exc)), "")
        raise ValueError(f"search.{name}: {exc}") from None
    return tuple(free), tuple(bounds), design


def _parse_scenarios(data, constants: PhysicalConstants) -> tuple[WeightedScenario, ...]:
    foot_ground = constants.friction.foot_ground
    if data is None:
        return tuple(WeightedScenario(ws.name, _on_ground(ws.scenario, constants), ws.weight) for ws in PAPER_SET)
    if not isinstance(data, list) or not data:
        raise ValueError(f"scenarios: must be a non-empty list of scenarios ({{name: flat, weight: 2}} or "
                         f"{{slope_deg: 10, payload_kg: 1, weight: 1}}), got {data!r:.60}")
    items = []
    for i, entry in enumerate(data):
        key = f"scenarios[{i}]"
        _mapping(entry, key, _SCENARIO_KEYS)
        weight = read_quantity(entry.get("weight", 1.0), None, f"{key}.weight")
        custom = {k: v for k, v in entry.items() if k not in ("name", "weight")}
        name = entry.get("name")
        if name is not None and not isinstance(name, str):
            raise ValueError(f"{key}.name: must be a string, got {name!r}")
        try:
            if not custom:
                if name is None:
                    raise ValueError(f"{key}: give a catalogue name (name: flat) or the scenario's keys "
                                     f"(slope_deg, payload_kg, friction, gait)")
                named = as_weighted_scenarios(name)[0]  # a catalogue name or a Gymnasium id
                items.append(WeightedScenario(named.name, _on_ground(named.scenario, constants), weight))
                continue
            values = {}
            for k, v in custom.items():
                if k == "gait":
                    if not isinstance(v, str):
                        raise ValueError(f"{key}.gait: must be a string, got {v!r}")
                    values[k] = v
                else:
                    values[k] = read_quantity(v, _SCENARIO_UNITS[k], f"{key}.{k}")
            values.setdefault("friction", foot_ground)
            scenario = Scenario(**values)
        except ValueError as exc:
            text = str(exc)
            raise ValueError(text if text.startswith(key) else f"{key}: {text}") from None
        items.append(WeightedScenario(name, scenario, weight) if name else (scenario, weight))
    try:
        return as_weighted_scenarios(items)
    except ValueError as exc:
        raise ValueError(f"scenarios: {exc}") from None


def _parse_evaluation(data, constants: PhysicalConstants, start: Morphology) -> EvaluationSettings:
    by_name = {f.name: f for f in _evaluation_fields()}
    _mapping(data, "evaluation", by_name)
    values = {}
    for k, v in data.items():
        if k == "weights":
            weights = _mapping(v, "evaluation.weights", EvaluationSettings().weight_map)
            values[k] = {o: read_quantity(w, None, f"evaluation.weights.{o}") for o, w in weights.items()}
        else:
            values[k] = by_name[k].read(v, f"evaluation.{k}")
    reference = None if start == Morphology() else start
    try:
        settings = EvaluationSettings(**values, constants=constants, reference_design=reference)
    except ValueError as exc:
        raise ValueError(f"evaluation: {str(exc).splitlines()[0]}") from None  # all-zero weights among them
    return settings


# ---------------------------------------------------------------------------------------------- writing
_WIDTH = 100


def _comment(text: str, indent: str) -> list[str]:
    return [f"{indent}# {line}" for line in textwrap.wrap(text, _WIDTH - len(indent) - 2)] if text else []


def study_init_text() -> str:
    """The paper's study as a study file: every value with its source (the constants' and the settings' ``#:``
    comments, ``parameters.csv``), each float exact (it loads back to exactly the defaults)."""
    from . import scenarios as _scenarios

    study = default_study()
    out = ["# A design study of hexapod-gym (docs/study.md): the robot's constants, the search space, the scenario",
           "# set and the evaluation.  Written by `hexapod-gym study init`: the paper's study (Burkus et al.,",
           "# Machines 2022), each value commented with its source.  A value may carry a unit (\"95 mm\",",
           "# \"19.6 kN/m\", {value: 95, unit: mm}); a bare number is the SI unit written here.  Delete what you do",
           "# not change: an absent key is the paper's value.",
           f"name: {json.dumps(study.name)}",
           "description: \"the paper's robot, search space and scenario set\"",
           "",
           "constants:"]
    for section, (cls, flds) in _constant_sections().items():
        out += _comment((cls.__doc__ or "").strip().splitlines()[0], "  ")
        out.append(f"  {section}:")
        sub = getattr(study.constants, section)
        for f in flds:
            out += _comment(f.comment, "    ")
            out.append(f"    {f.name}: {f.text(getattr(sub, f.name))}")
    out += ["", "# The 19 parameters (paper Table 2, converted to SI): a free one has its starting value and search",
            "# limits {start, lower, upper}; write {fixed: VALUE} to hold one at a value.  The starting design is",
            "# also the design the fitness is normalised by (paper Eq. 12: the initial structure).",
            "search:"]
    bounds = study.bounds_map
    for p in PARAMETERS:
        unit = parameter_unit(p.name)
        lo, hi = bounds[p.name]
        out += _comment(f"{p.description} ({p.group}; paper Table 2: initial value, lower and upper limit).", "  ")
        out.append(f"  {p.name}: {{start: {_quantity_text(getattr(study.start, p.name), unit)}, "
                   f"lower: {_quantity_text(lo, unit)}, upper: {_quantity_text(hi, unit)}}}")
    out += ["", *_comment(attribute_comments(_scenarios).get("PAPER_SET", ""), ""),
            "# A catalogue scenario by name (`hexapod-gym scenarios`), or {slope_deg, payload_kg, friction, gait,",
            "# weight}; a scenario without friction stands on constants.friction.foot_ground.",
            "scenarios:"]
    for ws in study.scenarios:
        out.append(f"  - {{name: {ws.name}, weight: {ws.weight!r}}}")
    out += ["", "# The evaluation settings (hexapod_gym.fitness.EvaluationSettings) but the constants (above).",
            "evaluation:"]
    for f in _evaluation_fields():
        value = getattr(study.settings, f.name)
        out += _comment(f.comment, "  ")
        if f.name == "weights":
            out.append("  weights: {" + ", ".join(f"{o}: {w!r}" for o, w in dict(value).items()) + "}")
        else:
            out.append(f"  {f.name}: {f.text(value)}")
    return "\n".join(out) + "\n"
