"""The README's code runs as written on a clone: every ```python block and every ``hexapod-gym …`` /
``python benchmarks/…`` command (in a code block or inline), each in its quick form, in a subprocess.

The quick forms of commands are ``doc_commands.QUICK_FORMS`` (shared with ``tests/test_docs.py``); a README
command that no row matches fails ``test_every_readme_command_has_a_quick_form``.  The Python blocks run as
scripts with the substitutions of ``PYTHON_QUICK`` (each must be found).  The README's scenario table is the
registry's, row for row.
"""

from __future__ import annotations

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

README = (ROOT / "README.md").read_text(encoding="utf-8")
#: Substitutions in the Python blocks: small budgets, one measured cycle (each must occur in some block).
PYTHON_QUICK = {
    "budget=40": "budget=4",
    'gym.make("Szabadka3-Uphill30-v0")': 'gym.make("Szabadka3-Uphill30-v0", measured_cycles=1)',
    "evaluate(paper_optimum())": "evaluate(paper_optimum(), settings=EvaluationSettings(measured_cycles=1))",
    "HexapodProblem()": "HexapodProblem(settings=EvaluationSettings(measured_cycles=1))",
    "budget=120, population=20,": "budget=8, population=4, measured_cycles=1, scenarios=('flat',), quiet=True,",
    "threads=2)": "threads=2, measured_cycles=1)",
}


def test_the_readme_is_a_front_page():
    assert len(README.splitlines()) <= 300
    cmds = commands(README)
    assert "hexapod-gym optimize" in cmds and len(python_blocks(README)) >= 3
    assert any(c.startswith("python benchmarks/paper_reproduction.py --optimum") for c in cmds)
    # the install and test commands that .ci/run runs, exactly
    ci = (ROOT / ".ci" / "run").read_text()
    for line in ("python3 -m venv .venv && . .venv/bin/activate && pip install -e '.[dev]'", "python -m pytest"):
        assert f"```bash\n{line}\n```" in README and line in ci


def test_every_readme_command_has_a_quick_form():
    missing = [c for c in commands(README) if quick_form(c) is None]
    assert not missing, f"README commands without a quick form in tests/doc_commands.py: {missing}"
    assert not delegation_problems(commands(README))
    assert not unexplained_shell_lines(README)


def test_files_named_by_readme_commands_are_versioned():
    bad = unversioned_inputs(commands(README))
    if bad is None:
        pytest.skip("not a git checkout")
    assert not bad


def test_the_readme_scenario_table_is_the_registry():
    from hexapod_gym.scenarios import CATALOGUE, GENERIC_ID

    rows = re.findall(r"^\| `(Szabadka3-[^`]+)` \| (?:`([^`]*)`)? *\| ([^|]+) \| ([^|]+) \|$", README, flags=re.M)
    assert [r[0] for r in rows] == [s.env_id for s in CATALOGUE] + [GENERIC_ID]
    for (env_id, name, slope, payload), s in zip(rows, CATALOGUE):
        assert (name, float(slope), float(payload)) == (s.name, s.scenario.slope_deg, s.scenario.payload_kg), env_id


def test_the_readme_option_list_names_every_kind_of_optimiser():
    from optimizers.registry import BUILTIN

    listed = re.search(r"`--optimizer \{([^}]*)\}`", README).group(1).split(",")
    assert {"ng:<name>", "optuna:<name>"} <= set(listed)
    assert set(listed) - {"ng:<name>", "optuna:<name>"} <= set(BUILTIN)


@pytest.mark.slow  # every command of the README, each in a process of its own
def test_every_readme_command_and_python_block_runs_in_its_quick_form(tmp_path):
    link_repository(tmp_path)
    jobs = [(c, argv(c, tmp_path / f"out{i}")) for i, c in enumerate(commands(README)) if runnable(c)]
    blocks = python_blocks(README)
    for i, block in enumerate(blocks):
        for old, new in PYTHON_QUICK.items():
            block = block.replace(old, new)
        script = tmp_path / f"readme_block_{i}.py"
        script.write_text(block)
        jobs.append((f"python block {i}", [sys.executable, script.name]))
    assert all(any(old in b for b in blocks) for old in PYTHON_QUICK)
    # a --resume continues a run that another command starts: those run after the others
    done = run_jobs(jobs, tmp_path)
    failed = [(c, out.stderr.strip().splitlines()[-3:]) for c, out in done.items() if out.returncode != 0]
    assert not failed, failed
    outputs = done
    assert "initial structure on this set: 12" in outputs["hexapod-gym evaluate --paper-optimum"].stdout
    assert "energy_norm_paper = f_E − 39·slope_deg" in outputs[
        "hexapod-gym validate --paper-optimum --out validation/"].stdout
    quick_start = next(i for i, b in enumerate(blocks) if "minimize(HexapodProblem()" in b)
    best = re.search(r"^(\S+) \{'outer_leg_y_distance'", outputs[f"python block {quick_start}"].stdout, flags=re.M)
    assert float(best.group(1)) < 1000  # the optimiser's best: no evaluation failed (1000) on the workers
    assert (tmp_path / "runs" / "from-code" / "history.csv").exists()  # the main job run from code
    assert (tmp_path / "walk.mp4").stat().st_size > 0 and (tmp_path / "validation" / "validation_tests.csv").exists()
    assert (tmp_path / "design" / "robot.xml").exists()


def test_the_readme_s_run_from_code_asks_whole_generations_of_every_phase():
    """The ``RunConfig`` example runs whole generations and without a warning (two-step's short phases)."""
    import warnings

    from hexapod_gym.app.config import RunConfig
    from hexapod_gym.app.runs import resolve_config
    from optimizers.minimize import build_optimizer

    block = next(b for b in python_blocks(README) if "RunConfig(" in b)
    call = re.search(r"RunConfig\((.*?)\)\n", block).group(1)
    kwargs = dict(re.findall(r"(optimizer)=\"([^\"]+)\"", call))
    kwargs.update({k: int(v) for k, v in re.findall(r"(budget|population)=(\d+)", call)})
    config = resolve_config(RunConfig(**kwargs))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, opt, budget = build_optimizer(_space_only(), config["optimizer"], config["options"],
                                         budget=config["budget"])
    phases = getattr(opt, "phase_budget", {"all": budget})
    assert all(n % kwargs["population"] == 0 for n in phases.values()), phases


def _space_only():
    """A problem with the hexapod's parameter space (the optimiser is built on the space alone)."""
    import numpy as np

    from hexapod_gym.morphology import PARAMETERS, Morphology
    from optimizers import ElementwiseProblem, ParameterSpace

    class Space(ElementwiseProblem):
        space = ParameterSpace(tuple(p.name for p in PARAMETERS), np.array([p.lower for p in PARAMETERS]),
                               np.array([p.upper for p in PARAMETERS]), Morphology().to_vector())

        def evaluate(self, x):
            raise AssertionError("not evaluated")

    return Space()


def test_the_readme_and_the_rl_page_quote_the_shipped_install_sizes():
    """The install sizes of the ``rl`` extra the README and the RL page give are the shipped measurement's."""
    import json

    import pandas as pd

    ref = ROOT / "benchmarks" / "reference" / "install_size"
    table = pd.read_csv(ref / "packages.csv")
    summary = {s["way"]: s for s in json.loads((ref / "summary.json").read_text())}
    readme, page = (ROOT / "README.md").read_text(), (ROOT / "docs" / "rl.md").read_text()
    text = {"README": " ".join(readme.split()), "rl.md": " ".join(page.split())}
    for way in ("pypi", "torch-cpu-first"):
        t = table[table.way == way]
        quoted = (f"{summary[way]['packages']} packages", f"{t.download_bytes.sum() / 1e9:.2f} GB of downloads",
                  f"{t.installed_bytes.sum() / 1e9:.2f} GB installed")
        for where, words in text.items():
            for q in quoted:
                assert q in words, (where, way, q)
    torch = table[(table.way == "torch-cpu-first") & (table.name == "torch")].iloc[0]
    assert f"a {torch.download_bytes / 1e9:.2f} GB wheel" in text["README"]
