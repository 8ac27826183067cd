"""A design as files a robot designer can open: the MuJoCo model (MJCF), a parameter sheet and a picture.

:func:`to_mjcf` writes the model that :func:`hexapod_gym.model.build_spec` builds, as MJCF, so that
``mujoco.MjModel.from_xml_path`` compiles it to the library's model exactly (every array of ``MjModel``
equal, bit for bit; ``tests/test_export.py`` checks it, and that both step to the same ``qpos``):

* ``MjSpec.to_xml()`` prints numbers with ``%g`` (6 significant digits), which would move the design's
  dimensions and masses by up to ~1e-6 relative.  Every numeric attribute of a named element (and of
  ``<option>``) is written again in full (the shortest decimal that reads back as the same double), taken from
  the spec, or — for what the writer derives (a capsule's ``fromto`` becomes ``pos``/``quat``/``size``,
  the camera's ``xyaxes`` a ``quat``) — from the compiled model.  A value is replaced only where its
  ``%g`` print is what the writer wrote, so nothing is ever put in the wrong place.  ``size`` is written
  with all three components (MuJoCo's default fills unwritten ones of a site with 0.005).  The unnamed
  ``<joint coef=…>`` entries of a fixed tendon take their coefficients from the compiled model's wraps.
* :func:`to_mjcf` compiles the text it returns and compares every array with the library's model; a
  difference (a MuJoCo whose writer emits something not restored here) raises ``RuntimeError``.
* Every body's inertial is written out (``<inertial pos quat mass diaginertia>``, from the compiled
  model) and ``<compiler inertiafromgeom="false">``: the file states each body's mass properties
  instead of leaving them to the compiler.  The geoms keep their ``mass`` attributes, which then only
  document how the body mass is made up (the XML says so in a comment).

:func:`parameter_sheet` lists every structural dimension (mm), every mass (kg; per component and per
body, and the total), the foot spring-damper, the gait and the scenario, each with its source.
:func:`export_design` writes ``robot.xml``, ``parameters.csv``, ``parameters.md``, ``morphology.json``
and ``robot.png`` (:func:`hexapod_gym.render.snapshot`, which renders with the default constants; offscreen,
``MUJOCO_GL=egl`` on headless Linux).
``hexapod-gym export --paper-optimum --out design/`` is the command.

MuJoCo's viewer opens the file: ``python -m mujoco.viewer --mjcf=design/robot.xml`` (it needs a display;
the tests load the file with ``mujoco.MjModel.from_xml_path``, which is what the viewer does with it).  The file
holds the robot, its motors and their position controllers, but not the gait: the joint targets of every control
period are computed in Python (:mod:`hexapod_gym.gait`).  Stepped on its own, as the viewer does, every target
stays 0 and the robot sinks to the ground; ``hexapod-gym render`` shows it walking.
"""

from __future__ import annotations

import json
import xml.etree.ElementTree as ET
from dataclasses import dataclass
from pathlib import Path

import mujoco
import numpy as np

from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .layout import LEG_NAMES
from .model import build_spec
from .morphology import PARAMETERS, Morphology
from .scenario import Scenario

__all__ = ["to_mjcf", "parameter_sheet", "export_design", "ExportedDesign"]

#: MJCF element → the ``MjSpec`` accessor of the element of that name.
_SPEC_ACCESSOR = {"body": "body", "geom": "geom", "joint": "joint", "site": "site", "camera": "camera",
                  "light": "light", "general": "actuator", "fixed": "tendon"}
#: MJCF element → (compiled-model accessor, attribute → model field) for values the writer derives.
_COMPILED = {"geom": ("geom", {"size": "size", "pos": "pos", "quat": "quat"}),
             "site": ("site", {"size": "size", "pos": "pos", "quat": "quat"}),
             "body": ("body", {"pos": "pos", "quat": "quat"}),
             "camera": ("cam", {"pos": "pos", "quat": "quat"})}

_NOTE = (" Written by hexapod_gym.export from the model the library builds (hexapod_gym.model.build_spec). "
         "Numbers are written in full (the shortest decimal of each double); each body's <inertial> is "
         "authoritative (inertiafromgeom=false), the geoms' mass attributes only show how it is made up. ")


def _numbers(text: str) -> list[float] | None:
    try:
        return [float(t) for t in text.split()]
    except ValueError:
        return None


def _shortest(v: float) -> str:
    text = repr(float(v))  # the shortest decimal that reads back as the same double
    return text[:-2] if text.endswith(".0") else text


def _full(values) -> str:
    return " ".join(_shortest(v) for v in np.atleast_1d(np.asarray(values, dtype=float)).ravel())


def _restore_precision(root: ET.Element, spec: mujoco.MjSpec, model: mujoco.MjModel) -> None:
    for el in root.iter():
        if el.tag == "option":
            sources = lambda attr: [getattr(spec.option, attr, None)]  # noqa: E731
        elif el.tag in _SPEC_ACCESSOR and "name" in el.attrib:
            name = el.attrib["name"]
            obj = getattr(spec, _SPEC_ACCESSOR[el.tag])(name)
            kind, fields = _COMPILED.get(el.tag, (None, {}))

            def sources(attr, obj=obj, kind=kind, fields=fields, name=name):
                found = [getattr(obj, attr, None)]
                if attr in fields:
                    found.append(getattr(getattr(model, kind)(name), fields[attr]))
                return found
        else:
            continue
        for attr, text in list(el.attrib.items()):
            written = _numbers(text)
            if attr == "name" or written is None:
                continue
            for source in sources(attr):
                if source is None or isinstance(source, str):
                    continue
                if np.asarray(source).dtype == np.float32:
                    break  # colours: %g of a float32 reads back as the same float32
                values = np.atleast_1d(np.asarray(source, dtype=float)).ravel()
                if len(values) >= len(written) and all(float(f"{v:g}") == w for v, w in zip(values, written)):
                    el.set(attr, _full(values if attr == "size" else values[: len(written)]))
                    break


def _restore_wrap_coefficients(root: ET.Element, model: mujoco.MjModel) -> None:
    """A fixed tendon's ``<joint coef=…>`` children are unnamed: their coefficients come from the compiled
    model's wraps of that tendon, in order."""
    for el in root.iter("fixed"):
        tendon = model.tendon(el.attrib["name"])
        adr = int(model.tendon_adr[tendon.id])
        for k, child in enumerate(el.findall("joint")):
            coef = float(model.wrap_prm[adr + k])
            if "coef" in child.attrib and float(child.attrib["coef"]) == float(f"{coef:g}"):
                child.set("coef", _shortest(coef))


def _write_inertials(root: ET.Element, model: mujoco.MjModel) -> None:
    root.find("compiler").set("inertiafromgeom", "false")
    for el in root.iter("body"):
        body = model.body(el.attrib["name"])
        el.insert(0, ET.Element("inertial", {"pos": _full(body.ipos), "quat": _full(body.iquat),
                                             "mass": _full(body.mass), "diaginertia": _full(body.inertia)}))


def to_mjcf(morphology=None, scenario: Scenario = Scenario(), constants: PhysicalConstants = DEFAULT_CONSTANTS) -> str:
    """The MJCF text of ``morphology`` on ``scenario`` (see the module docstring for what it guarantees)."""
    spec, _ = build_spec(Morphology.coerce(morphology), scenario, constants)
    model = spec.compile()
    root = ET.fromstring(spec.to_xml())
    _restore_precision(root, spec, model)
    _restore_wrap_coefficients(root, model)
    _write_inertials(root, model)
    root.insert(0, ET.Comment(_NOTE))
    ET.indent(root, space="  ")
    text = ET.tostring(root, encoding="unicode") + "\n"
    differing = _differing_arrays(model, mujoco.MjModel.from_xml_string(text))
    if differing:  # a MuJoCo whose writer emits something this module does not restore
        raise RuntimeError(f"the MJCF does not compile to the library's model (differing: {', '.join(differing)}); "
                           f"MuJoCo {mujoco.__version__}'s XML writer needs a look")
    return text


def _differing_arrays(a: mujoco.MjModel, b: mujoco.MjModel) -> list[str]:
    """The ``MjModel`` array fields in which ``a`` and ``b`` differ (bit for bit; NaN equals NaN)."""
    names = [n for n in dir(a) if not n.startswith("_") and isinstance(getattr(a, n), np.ndarray)]
    return [n for n in names if not np.array_equal(getattr(a, n), getattr(b, n), equal_nan=True)]


def parameter_sheet(morphology=None, scenario: Scenario = Scenario(),
                    constants: PhysicalConstants = DEFAULT_CONSTANTS):
    """The design as a table: ``section, name, value, unit, source`` (lengths in mm, masses in kg)."""
    import pandas as pd

    m = Morphology.coerce(morphology)
    spec, lay = build_spec(m, scenario, constants)
    model = spec.compile()
    g, sim = constants.geometry, constants.simulation
    rows: list[tuple] = []

    def add(section, name, value, unit, source):
        rows.append((section, name, float(value) if not isinstance(value, str) else value, unit, source))

    for p in PARAMETERS:
        if p.unit == "m":
            section = "structure" if p.group == "structural" else "gait"
            add(section, p.name, getattr(m, p.name) * 1e3, "mm", f"morphology ({p.description})")
        else:
            unit = p.unit.replace("*", "·")
            add("spring-damper", p.name, getattr(m, p.name), unit, f"morphology ({p.description})")
    add("structure", "body_length", g.body_length * 1e3, "mm", "GeometryConstants")
    add("structure", "body_width", lay.body_width * 1e3, "mm", "max Y distance + GeometryConstants.body_width_margin")
    add("structure", "body_shell_height", g.body_height_shell * 1e3, "mm", "GeometryConstants")
    for i, leg in enumerate(LEG_NAMES):
        for axis, value in zip("xyz", lay.attachment[i]):
            add("structure", f"{leg}_coxa_{axis}", value * 1e3, "mm", "layout: attachment point, body frame")
        add("structure", f"{leg}_femur_length", lay.femur_length[i] * 1e3, "mm", "layout")
        add("structure", f"{leg}_tibia_length", lay.tibia_length[i] * 1e3, "mm", "layout")
    add("structure", "foot_radius", g.foot_radius * 1e3, "mm", "GeometryConstants")
    add("structure", "foot_spring_travel", g.foot_travel * 1e3, "mm", "GeometryConstants (±)")
    for geom in spec.geoms:
        if geom.mass > 0:
            add("mass (component)", geom.name, geom.mass, "kg", "MassConstants via model.build_spec")
    for b in range(1, model.nbody):
        add("mass (body)", f"{model.body(b).name}_body", model.body_mass[b], "kg", "compiled model")
    add("mass (body)", "robot_total", model.body_subtreemass[model.body("torso").id], "kg",
        "compiled model (paper Eq. 4, with the payload)")
    add("gait", "gait", scenario.gait, "", "scenario")
    add("gait", "duty_factor", scenario.duty_factor, "", "paper §4.4 / scenario.GAITS")
    add("gait", "cycle_period", sim.cycle_period_s, "s", "SimulationConstants")
    add("gait", "control_rate", sim.control_rate_hz, "Hz", "SimulationConstants (paper §3)")
    add("gait", "timestep", sim.timestep * 1e3, "ms", "SimulationConstants")
    add("scenario", "ground_slope", scenario.slope_deg, "deg", "scenario")
    add("scenario", "payload_mass", scenario.payload_kg, "kg", "scenario")
    add("scenario", "ground_friction", scenario.friction, "", "scenario")
    return pd.DataFrame(rows, columns=["section", "name", "value", "unit", "source"])


@dataclass(frozen=True)
class ExportedDesign:
    """The files :func:`export_design` wrote (``picture`` is ``None`` when no picture was asked for)."""

    mjcf: Path
    sheet_csv: Path
    sheet_md: Path
    morphology_json: Path
    picture: Path | None


def _markdown(sheet, morphology: Morphology, scenario: Scenario) -> str:
    lines = ["# Szabad(ka)-III design", "", f"Scenario: {scenario.label}.", ""]
    for section, part in sheet.groupby("section", sort=False):
        part = part.drop(columns="section").assign(
            value=[v if isinstance(v, str) else f"{v:.6g}" for v in part["value"]])  # 6 digits here, all in the CSV
        lines += [f"## {section}", "", part.to_markdown(index=False, colalign=("left", "right", "left", "left")), ""]
    lines += ["Open the model: `python -m mujoco.viewer --mjcf=robot.xml`.  It holds no gait (the joint targets of "
              "each control period are computed in Python), so stepped in the viewer the robot sinks to the ground; "
              "`hexapod-gym render` shows it walking.", ""]
    return "\n".join(lines)


def export_design(morphology, out, *, scenario: Scenario = Scenario(), constants: PhysicalConstants = DEFAULT_CONSTANTS,
                  picture: bool = True, width: int = 640, height: int = 480, settings=None) -> ExportedDesign:
    """Write the design's files into the directory ``out`` (created if needed); see the module docstring.
    ``settings``: the ``EvaluationSettings`` the picture is rendered with (default: ``constants``')."""
    m = Morphology.coerce(morphology)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    mjcf = out / "robot.xml"
    mjcf.write_text(to_mjcf(m, scenario, constants))
    sheet = parameter_sheet(m, scenario, constants)
    csv, md = out / "parameters.csv", out / "parameters.md"
    sheet.to_csv(csv, index=False)
    md.write_text(_markdown(sheet, m, scenario))
    js = out / "morphology.json"
    js.write_text(json.dumps(m.to_dict(), indent=1) + "\n")
    png = None
    if picture:
        from .render import save_picture, snapshot

        if settings is None and constants != DEFAULT_CONSTANTS:
            from .fitness import EvaluationSettings

            settings = EvaluationSettings(constants=constants)
        png = save_picture(out / "robot.png", snapshot(m, scenario, width=width, height=height, settings=settings))
    return ExportedDesign(mjcf, csv, md, js, png)
