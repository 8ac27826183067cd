"""MkDocs hooks: the tables and reports of the documentation, made from the package and its shipped files.

Nothing here is typed by hand: a page says what it wants in an HTML comment and the hook writes it at build
time, so a change of the package or a re-run of a report changes the site.

* ``<!-- table: parameters -->``: the 19 parameters (``hexapod_gym.morphology.PARAMETERS``);
* ``<!-- table: scenarios -->``: the registered scenario ids (``hexapod_gym.scenarios.CATALOGUE``);
* ``<!-- table: constants -->``: every constant of ``hexapod_gym/constants.py`` with its value and source;
* ``<!-- table: optimizers -->``: the optimiser registry's built-in names (``optimizers.registry.BUILTIN``);
* ``<!-- cli -->``: the ``--help`` of every ``hexapod-gym`` command (``hexapod_gym.app.cli.build_parser``);
* ``<!-- csv: PATH -->``: a CSV file of the repository as a table;
* ``<!-- quote: PATH -->``: a Markdown report of the repository, its headings moved under the page's, its figures
  copied into the site; ``<!-- quote-optional: PATH -->`` the same, or a note when the file is not there (a
  folder: its ``report.md``, else its first ``*.md``);
* ``<!-- file: PATH LANG -->``: a file of the repository as a code block (an example, ``CITATION.cff``);
* ``<!-- value: GROUP.FIELD [UNIT] -->``, anywhere in a line: a constant's default (``hexapod_gym/constants.py``).
"""

from __future__ import annotations

import argparse
import ast
import csv
import posixpath
import re
from dataclasses import MISSING, fields
from pathlib import Path

from mkdocs.structure.files import File

ROOT = Path(__file__).resolve().parents[1]
_DIRECTIVE = re.compile(r"^<!-- (table|cli|csv|quote|quote-optional|file)(?::\s*(.*?))? -->$", re.M)
_SPHINX_ROLE = re.compile(r":(?:py:)?(?:meth|class|func|mod|data|attr|obj|exc):(?=<code)")
#: where the figures of quoted reports go in the site
_FIGURES = "reference"


# ---------------------------------------------------------------------------------------------- tables
def parameters_table() -> str:
    """One table per group (structural, spring-damper, walking), in the package's order."""
    from hexapod_gym.morphology import PARAMETERS

    titles = {"structural": "Structural", "spring_damper": "Foot spring-damper", "walking": "Walking algorithm"}
    out = []
    for group in dict.fromkeys(p.group for p in PARAMETERS):
        out += [f"### {titles.get(group, group)}", "",
                "| name | meaning (paper Table 2) | unit | initial | search limits | physically valid |",
                "|---|---|---|---|---|---|"]
        for p in PARAMETERS:
            if p.group == group:
                unit = p.unit.replace("*", "·")
                out.append(f"| `{p.name}` | {p.description} | {unit} | {p.initial:g} | [{p.lower:g}, {p.upper:g}] "
                           f"| {p.valid_range_text().replace('*', '·')} |")
        out.append("")
    return "\n".join(out)


def scenarios_table() -> str:
    from hexapod_gym.scenarios import CATALOGUE, GENERIC_ID

    rows = ["| id | name | slope [deg] | payload [kg] | friction | gait |", "|---|---|---|---|---|---|"]
    for s in CATALOGUE:
        sc = s.scenario
        rows.append(f"| `{s.env_id}` | `{s.name}` | {sc.slope_deg:g} | {sc.payload_kg:g} | {sc.friction:g} "
                    f"| {sc.gait} |")
    rows.append(f"| `{GENERIC_ID}` | | `slope_deg=` | `payload_kg=` | `friction=` | `gait=` (`ripple`, `tripod`, "
                "`wave`) |")
    return "\n".join(rows)


def constants_table() -> str:
    """Every field of the constants' dataclasses: its value and the ``#:`` comment above it (its source)."""
    import hexapod_gym.constants as constants

    path = Path(constants.__file__)
    comments = _field_comments(path.read_text(encoding="utf-8"))
    out = []
    for name in constants.PhysicalConstants.__dataclass_fields__:
        cls = type(getattr(constants.DEFAULT_CONSTANTS, name))
        out += [f"**`{cls.__name__}`** (`DEFAULT_CONSTANTS.{name}`): {_first_line(cls.__doc__)}", "",
                "| field | default | meaning and source |", "|---|---|---|"]
        for f in fields(cls):
            value = f.default if f.default is not MISSING else f.default_factory()
            text = comments.get((cls.__name__, f.name), "") or "(as the field above)"
            out.append(f"| `{f.name}` | `{value!r}` | {text} |")
        out.append("")
    return "\n".join(out)


def _first_line(doc: str | None) -> str:
    return " ".join((doc or "").strip().split("\n\n")[0].split())


def _field_comments(source: str) -> dict[tuple[str, str], str]:
    """``(class, field)`` → the ``#:`` comment lines just above the field, joined."""
    lines = source.splitlines()
    out = {}
    for node in ast.parse(source).body:
        if not isinstance(node, ast.ClassDef):
            continue
        for stmt in node.body:
            if isinstance(stmt, ast.AnnAssign) and isinstance(stmt.target, ast.Name):
                i, text = stmt.lineno - 2, []
                while i >= 0 and lines[i].strip().startswith("#:"):
                    text.insert(0, lines[i].strip()[2:].strip())
                    i -= 1
                out[(node.name, stmt.target.id)] = " ".join(text).replace("|", "\\|")
    return out


def optimizers_table() -> str:
    from optimizers.registry import BUILTIN

    rows = ["| name | class | kind |", "|---|---|---|"]
    for name, target in BUILTIN.items():
        module, attr = target.split(":")
        kind = ("multi-objective" if module.startswith("optimizers.mo_") else
                "single-objective, multi-fidelity" if module == "optimizers.multi_fidelity" else "single-objective")
        rows.append(f"| `{name}` | `{module}.{attr}` | {kind} |")
    rows.append("| `ng:<name>` | any optimiser of nevergrad's registry | single-objective |")
    rows.append("| `optuna:<SamplerName>` | any sampler class of the installed Optuna (`optuna` extra) | both |")
    return "\n".join(rows)


def cli_reference() -> str:
    from hexapod_gym.app.cli import build_parser

    parser = build_parser()
    out = ["```text", _help(parser), "```", ""]
    for action in parser._actions:  # argparse keeps its sub-commands here, in the order they were added
        if isinstance(action, argparse._SubParsersAction):
            for name, sub in action.choices.items():
                out += [f"### `hexapod-gym {name}`", "", "```text", _help(sub), "```", ""]
    return "\n".join(out)


def _help(parser: argparse.ArgumentParser) -> str:
    import os

    old = os.environ.get("COLUMNS")
    os.environ["COLUMNS"] = "86"
    try:
        return parser.format_help().rstrip()
    finally:
        if old is None:
            os.environ.pop("COLUMNS", None)
        else:
            os.environ["COLUMNS"] = old


def csv_table(arg: str) -> str:
    """``PATH`` or ``PATH col1,col2``: the file's rows, all columns or the named ones."""
    path, _, cols = arg.partition(" ")
    with open(ROOT / path, newline="", encoding="utf-8") as fh:
        rows = list(csv.reader(fh))
    if cols:
        keep = [rows[0].index(c) for c in cols.split(",")]
        rows = [[r[i] for i in keep] for r in rows]
    head, body = rows[0], rows[1:]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    lines += ["| " + " | ".join(_short(v) for v in r) + " |" for r in body]
    return "\n".join(lines) + f"\n\n(`{path}`)"


def _short(v: str) -> str:
    try:
        x = float(v)
    except ValueError:
        return v.replace("|", "\\|")
    return v if x.is_integer() and "." not in v else f"{x:.4g}"


# ---------------------------------------------------------------------------------------------- reports
def report_path(path: str) -> Path | None:
    p = ROOT / path
    if p.is_dir():
        cands = [p / "report.md"] if (p / "report.md").is_file() else sorted(p.glob("*.md"))
        return cands[0] if cands else None
    return p if p.is_file() else None


def quote_report(path: Path, page_level: int = 2) -> str:
    """The report's text with its headings demoted below ``page_level`` and its figures pointed into the site;
    a figure the repository does not ship becomes a note."""
    rel = path.relative_to(ROOT).as_posix()
    folder = posixpath.dirname(rel)
    text = path.read_text(encoding="utf-8")

    def heading(m):
        return "#" * min(6, len(m.group(1)) + page_level) + " "

    def figure(m):
        alt, target = m.group(1), m.group(2)
        if re.match(r"[a-z]+://", target):
            return m.group(0)
        src = posixpath.normpath(posixpath.join(folder, target))
        if not (ROOT / src).is_file():
            return f"*(figure `{target}` is written by the command that makes this report; it is not shipped)*"
        return f"![{alt}]({_FIGURES}/{src})"

    text = re.sub(r"^(#{1,6}) ", heading, text, flags=re.M)
    text = re.sub(r"!\[([^\]]*)\]\(([^)\s]+)\)", figure, text)
    return text.rstrip() + f"\n\n*Quoted from `{rel}`.*"


def _directive(kind: str, arg: str | None) -> str:
    arg = (arg or "").strip()
    if kind == "table":
        return {"parameters": parameters_table, "scenarios": scenarios_table, "constants": constants_table,
                "optimizers": optimizers_table}[arg]()
    if kind == "cli":
        return cli_reference()
    if kind == "csv":
        return csv_table(arg)
    if kind == "file":
        path, _, lang = arg.partition(" ")
        return f"```{lang or 'text'}\n" + (ROOT / path).read_text(encoding="utf-8").rstrip() + "\n```"
    found = report_path(arg)
    if found is None:
        if kind == "quote-optional":
            return f"*(`{arg}` is not in this version of the repository.)*"
        raise FileNotFoundError(f"docs quote {arg!r}: no such report")
    return quote_report(found)


#: ``<!-- value: simulation.timestep ms -->``: a field of ``DEFAULT_CONSTANTS`` (or a property such as
#: ``simulation.substeps``), in the unit given after it
_VALUE = re.compile(r"<!-- value: ([\w.]+)(?: (ms|mm|deg|Hz))? -->")
_SCALE = {None: 1.0, "ms": 1e3, "mm": 1e3, "Hz": None, "deg": 180 / 3.141592653589793}


def constant_value(path: str, unit: str | None = None) -> str:
    from hexapod_gym.constants import DEFAULT_CONSTANTS

    value = DEFAULT_CONSTANTS
    for part in path.split("."):
        value = getattr(value, part)
    if unit == "Hz":  # a time step [s] as a rate
        return f"{1 / value:g} Hz"
    return f"{value * _SCALE[unit]:.6g}" + (f" {unit}" if unit else "")


def expand(markdown: str) -> str:
    markdown = _VALUE.sub(lambda m: constant_value(m.group(1), m.group(2)), markdown)
    return _DIRECTIVE.sub(lambda m: _directive(m.group(1), m.group(2)), markdown)


# ---------------------------------------------------------------------------------------------- MkDocs events
def on_page_markdown(markdown, page, config, files):
    return expand(markdown)


def on_page_content(html, page, config, files):
    """Docstrings written for Sphinx mark references as ``:class:`Name```; the reference reads as plain code here."""
    return _SPHINX_ROLE.sub("", html)


def on_files(files, config):
    """Every figure under ``benchmarks/reference/`` becomes a file of the site (``reference/...``), so the quoted
    reports show them; ``CHANGELOG.md`` is the changelog page."""
    for png in sorted((ROOT / "benchmarks" / "reference").rglob("*.png")):
        files.append(File.generated(config, f"{_FIGURES}/{png.relative_to(ROOT).as_posix()}", abs_src_path=str(png)))
    files.append(File.generated(config, "changelog.md", content=_changelog()))
    return files


def _changelog() -> str:
    return (ROOT / "CHANGELOG.md").read_text(encoding="utf-8")


__all__ = ["expand", "parameters_table", "scenarios_table", "constants_table", "quote_report", "report_path"]
