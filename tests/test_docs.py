"""The documentation site: every Python block and command of ``docs/*.md`` runs in a quick form, every shell line
is either run or says why not, and the hooks that write the site's tables do so from the package's own data.

The blocks are written to run quickly as they stand (one measured cycle, small budgets); ``PYTHON_QUICK`` lists
the few substitutions that remain (each must be found).  A command that several texts show runs once, in the
test of the first (``OWNER``).  ``mkdocs build --strict`` itself runs in ``.ci/run``.
"""

from __future__ import annotations

import importlib.util
import re
import sys

import pytest

from doc_commands import (
    ROOT,
    argv,
    commands,
    delegation_problems,
    link_repository,
    python_blocks,
    quick_form,
    run_jobs,
    runnable,
    unexplained_shell_lines,
    unversioned_inputs,
)

DOCS = sorted((ROOT / "docs").glob("*.md"))
TEXT = {p.name: p.read_text(encoding="utf-8") for p in DOCS}
#: page → {text: replacement} for its Python blocks (each must occur on that page)
PYTHON_QUICK: dict[str, dict[str, str]] = {}
#: command → the one text whose test runs it: the README (tests/test_readme.py) or the first page showing it
OWNER: dict[str, str] = dict.fromkeys(commands((ROOT / "README.md").read_text(encoding="utf-8")), "README.md")
for _name, _text in TEXT.items():
    for _c in commands(_text):
        OWNER.setdefault(_c, _name)


def _hooks():
    spec = importlib.util.spec_from_file_location("docs_hooks", ROOT / "docs" / "hooks.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_every_page_of_the_navigation_exists_and_every_page_is_in_it():
    import yaml

    config = yaml.safe_load((ROOT / "mkdocs.yml").read_text())

    def pages(nav):
        for item in nav:
            value = next(iter(item.values())) if isinstance(item, dict) else item
            yield from (pages(value) if isinstance(value, list) else [value])

    nav = list(pages(config["nav"]))
    generated = {"changelog.md"}  # the hook adds CHANGELOG.md as this page
    assert set(nav) - generated == set(TEXT), (set(nav) ^ set(TEXT))
    assert "changelog.md" in nav and (ROOT / "CHANGELOG.md").is_file()


def test_every_docs_command_has_a_quick_form_and_every_shell_line_is_accounted_for():
    for name, text in TEXT.items():
        missing = [c for c in commands(text) if quick_form(c) is None]
        assert not missing, (name, missing)
        assert not delegation_problems(commands(text)), name
        assert not unexplained_shell_lines(text), (name, unexplained_shell_lines(text))
        bad = unversioned_inputs(commands(text))
        assert not bad, (name, bad)


@pytest.mark.slow  # each page's commands and code, run in their quick forms: minutes in all, as the README's
@pytest.mark.parametrize("page", [name for name, text in TEXT.items()
                                  if python_blocks(text) or name in OWNER.values()])
def test_every_python_block_and_command_of_the_page_runs(page, tmp_path):
    text = TEXT[page]
    link_repository(tmp_path)
    jobs = []
    for i, block in enumerate(python_blocks(text)):
        for old, new in PYTHON_QUICK.get(page, {}).items():
            assert old in text, (page, old)
            block = block.replace(old, new)
        script = tmp_path / f"block_{i}.py"
        script.write_text(block)
        jobs.append((f"python block {i}", [sys.executable, script.name]))
    cmds = [c for c in commands(text) if runnable(c) and OWNER[c] == page]
    jobs += [(c, argv(c, tmp_path / f"out{i}")) for i, c in enumerate(cmds)]
    done = run_jobs(jobs, tmp_path)
    failed = [(c, out.stderr.strip().splitlines()[-4:]) for c, out in done.items() if out.returncode != 0]
    assert not failed, failed


# ---------------------------------------------------------------------------------------------- the hooks
def test_the_parameter_table_is_the_package_table():
    from hexapod_gym.morphology import PARAMETERS

    table = _hooks().parameters_table()
    rows = re.findall(r"^\| `(\w+)` \| ([^|]+) \| ([^|]+) \| ([^|]+) \| \[([^,]+), ([^\]]+)\] \|", table, flags=re.M)
    assert [r[0] for r in rows] == [p.name for p in PARAMETERS]
    for (name, meaning, unit, initial, lo, hi), p in zip(rows, PARAMETERS):
        assert meaning == p.description and unit == p.unit.replace("*", "·"), name
        assert (float(initial), float(lo), float(hi)) == (p.initial, p.lower, p.upper), name


def test_the_scenario_and_optimizer_tables_are_the_registries():
    from hexapod_gym.envs import ENV_IDS
    from optimizers.registry import BUILTIN

    hooks = _hooks()
    assert re.findall(r"^\| `(Szabadka3[^`]*)`", hooks.scenarios_table(), flags=re.M) == list(ENV_IDS)
    assert set(re.findall(r"^\| `([\w-]+)` \|", hooks.optimizers_table(), flags=re.M)) == set(BUILTIN)


def test_the_constants_table_has_every_field_with_its_source_comment():
    from dataclasses import fields

    import hexapod_gym.constants as c

    table = _hooks().constants_table()
    for group in c.PhysicalConstants.__dataclass_fields__:
        for f in fields(type(getattr(c.DEFAULT_CONSTANTS, group))):
            assert f"| `{f.name}` | `{getattr(getattr(c.DEFAULT_CONSTANTS, group), f.name)!r}` |" in table, f.name
    assert "| `resistance_ohm` | `4.1` | Terminal resistance R [Ω] (assumed, typical of the series). |" in table


def test_a_quoted_report_moves_its_headings_and_figures_and_a_missing_one_is_refused(tmp_path, monkeypatch):
    hooks = _hooks()
    text = hooks.expand("<!-- quote: benchmarks/reference/optimizer_comparison/report.md -->")
    assert text.startswith("### Optimiser comparison")  # "#" under the page's "##"
    assert "![fixed budget](reference/benchmarks/reference/optimizer_comparison/fixed_budget.png)" in text
    assert "*Quoted from `benchmarks/reference/optimizer_comparison/report.md`.*" in text
    with pytest.raises(FileNotFoundError, match="no such report"):
        hooks.expand("<!-- quote: benchmarks/reference/nothing/report.md -->")
    assert "not in this version" in hooks.expand("<!-- quote-optional: benchmarks/reference/nothing/ -->")
    # an optional folder quotes its report once it exists
    folder = tmp_path / "claims"
    folder.mkdir()
    (folder / "table.md").write_text("# Claims\n\n| a |\n|---|\n| 1 |\n")
    monkeypatch.setattr(hooks, "ROOT", tmp_path)
    assert hooks.expand("<!-- quote-optional: claims/ -->").startswith("### Claims")
    # a figure the report names but the repository does not ship becomes a note, not a broken link
    (folder / "report.md").write_text("# Claims\n\n![validation](validation.png)\n")
    text = hooks.expand("<!-- quote: claims/report.md -->")
    assert "validation.png" in text and "](reference/claims/validation.png)" not in text


def test_a_csv_directive_quotes_the_file_and_its_named_columns():
    table = _hooks().expand("<!-- csv: benchmarks/reference/paper_conventions/study.csv variant,doc -->")
    assert table.splitlines()[0] == "| variant | doc |" and "| defaults |" in table


def test_a_value_directive_writes_the_constant_in_the_unit_asked():
    from hexapod_gym.constants import DEFAULT_CONSTANTS

    hooks = _hooks()
    sim = DEFAULT_CONSTANTS.simulation
    assert hooks.expand("step <!-- value: simulation.timestep ms -->.") == f"step {sim.timestep * 1e3:g} ms."
    assert hooks.expand("<!-- value: simulation.substeps -->") == f"{sim.substeps}"
    assert hooks.expand("<!-- value: simulation.fall_tilt_rad deg -->") == "45 deg"
    assert hooks.expand("<!-- value: friction.foot_ground -->") == f"{DEFAULT_CONSTANTS.friction.foot_ground:g}"


def _old_beside_new(section: str) -> dict[str, tuple[float, int]]:
    """``docs/benchmarks.md``'s old-beside-new table under the heading ``section``: optimiser → (current model's
    median, its rank)."""
    body = TEXT["benchmarks.md"].split(f"## {section}\n", 1)[1].split("\n## ", 1)[0]
    rows = re.findall(r"^\| `([^`]+)` \| [^|]+ \| ([\d.]+) \((\d+)\) \|$", body, flags=re.M)
    return {name: (float(new), int(rank)) for name, new, rank in rows}


@pytest.mark.parametrize(("section", "folder", "digits", "higher_is_better"), [
    ("Optimiser comparison", "optimizer_comparison", 3, False),
    ("Multi-objective comparison", "pareto/comparison", 4, True),
])
def test_a_comparison_s_old_beside_new_table_quotes_the_shipped_report(section, folder, digits, higher_is_better):
    """The current model's column of the benchmarks page's comparison table is the shipped ``final_table.csv``:
    every optimiser of the report, its median to the digits shown, and its rank by that median."""
    import pandas as pd

    table = _old_beside_new(section)
    medians = pd.read_csv(ROOT / "benchmarks" / "reference" / folder / "final_table.csv", index_col=0)["median"]
    assert set(table) == set(medians.index)
    ranks = medians.rank(ascending=not higher_is_better, method="min").astype(int)
    for name, (median, rank) in table.items():
        assert median == round(medians[name], digits) and rank == ranks[name], name
