"""The README's code runs as written on a clone: every ```python block and every ``hexapod-gym …`` /
``python benchmarks/…`` command (in a code block or inline), each in its quick form, in a subprocess.

The quick form of a command is found in ``QUICK_FORMS`` below: the first row whose pattern matches the README
command says what is appended or substituted (small budgets, one measured cycle, ``--quick``), or — for the
benchmarks whose quick runs take minutes and already have their own test — which test runs the script in its
quick mode.  A README command that no row matches fails ``test_every_readme_command_has_a_quick_form``: adding a
command to the README means adding its quick form here.  A span holding ``…`` is a pattern in prose, not a
command.  The Python blocks run as scripts with the substitutions of ``PYTHON_QUICK`` (each must be found).

Commands run in a temporary directory with ``benchmarks`` linked to the repository's, so every file a command
reads comes from the repository (``test_files_named_by_readme_commands_are_versioned``) and every output stays
in the temporary directory.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

import pytest

ROOT = Path(__file__).resolve().parents[1]
README = (ROOT / "README.md").read_text(encoding="utf-8")
_PREFIXES = ("hexapod-gym", "python benchmarks/")

#: README command pattern → ("run", what to append, substitutions) or ("delegated", test, reason).
QUICK_FORMS: list[tuple[str, tuple]] = [
    (r"^hexapod-gym optimize --executor dask://HOST:8786",  # a LocalCluster stands for the scheduler
     ("run", "--budget 8 --cycles 1 --scenario flat --no-figures --quiet --out {out}",
      {"dask://HOST:8786": "dask-local", "--workers 16": "--workers 1"})),
    (r"^hexapod-gym optimize\b", ("run", "--budget 8 --cycles 1 --scenario flat --no-figures --quiet --out {out}", {})),
    (r"^hexapod-gym evaluate\b", ("run", "--cycles 1", {})),
    (r"^hexapod-gym validate\b", ("run", "--quick --workers 1", {})),
    (r"^hexapod-gym render\b", ("run", "--seconds 0.2 --width 64 --height 48 --quiet", {})),
    (r"^hexapod-gym (scenarios|--version|--help)$", ("run", "", {})),
    # commands of other parts of the README (argparse keeps the last --budget/--population given)
    (r"^hexapod-gym export\b", ("run", "--width 64 --height 48", {})),
    (r"^hexapod-gym pareto --resume\b", ("run", "--quiet --no-figures", {})),
    (r"^hexapod-gym pareto\b", ("run", "--budget 6 --population 4 --scenario flat --cycles 1 --executor serial "
                                      "--quiet --no-figures --out {out}", {})),
    (r"^python benchmarks/paper_reproduction\.py\b", ("run", "--quick --workers 1 --out {out}", {})),
    (r"^python benchmarks/simulation_speed\.py --batch$",
     ("delegated", "tests/test_benchmarks.py::test_simulation_speed_quick", "its quick mode runs the batch rows")),
    (r"^python benchmarks/simulation_speed\.py$",
     ("delegated", "tests/test_benchmarks.py::test_simulation_speed_quick", "its quick mode takes ≈ 30 s of CPU")),
    (r"^python benchmarks/optimizer_comparison\.py$",
     ("delegated", "tests/test_benchmarks.py::test_optimizer_comparison_and_paper_reproduction_quick",
      "7 optimisers × 2 seeds even in quick mode")),
    (r"^python benchmarks/main_job_memory\.py\b",
     ("delegated", "tests/test_benchmarks.py::test_main_job_memory_quick_measures_each_executor_and_compares_their_"
      "histories", "two full main jobs (≈ 26 min); its quick mode runs both modes")),
    (r"^python benchmarks/paper_conventions\.py$",
     ("delegated", "tests/test_benchmarks.py::test_paper_conventions_quick", "a study of every convention variant")),
    (r"^python benchmarks/timestep_convergence\.py$",
     ("delegated", "tests/test_benchmarks.py::test_timestep_convergence_quick", "24 designs at four time steps")),
    (r"^python benchmarks/choose_cycle_period\.py$",
     ("delegated", "tests/test_benchmarks.py::test_robustness_sweep_and_cycle_period_quick", "a sweep of periods")),
    (r"^python benchmarks/pareto_comparison\.py\b",
     ("delegated", "tests/test_pareto_benchmark.py::test_pareto_comparison_quick", "several MO optimisers × seeds")),
    (r"^python benchmarks/paper_conventions\.py --cr\b", ("run", "", {})),
    (r"^python benchmarks/reliability_store\.py\b",
     ("delegated",
      "tests/test_optimizers_benchmark.py::test_reliability_quick_mode_runs_the_store_scenarios_without_a_failure",
      "its quick mode has its own test")),
    (r"^python benchmarks/reliability_attack\.py\b",
     ("delegated", "tests/test_reliability_attack.py::test_quick_attack_finds_no_failure", "it has its own test")),
    (r"^python benchmarks/optimizer_throughput\.py\b",
     ("delegated", "tests/test_optimizers_benchmark.py::test_quick_mode_writes_every_measurement",
      "≈ 100 s of CPU in quick mode on the hexapod problem; its test runs the quick mode on the cheap problem")),
]
#: Substitutions in the Python blocks: small budgets, one measured cycle (each must occur in some block).
PYTHON_QUICK = {
    "budget=40": "budget=4",
    'gym.make("Szabadka3-Uphill30-v0")': 'gym.make("Szabadka3-Uphill30-v0", measured_cycles=1)',
    "evaluate(paper_optimum())": "evaluate(paper_optimum(), "
                                 "settings=hexapod_gym.EvaluationSettings(measured_cycles=1))",
    "HexapodProblem()": "HexapodProblem(settings=hexapod_gym.EvaluationSettings(measured_cycles=1))",
    "RunConfig(budget=120, population=10, seed=1,": "RunConfig(budget=6, population=2, seed=1, measured_cycles=1, "
                                                     "scenarios=('flat',), quiet=True,",
}


def _fenced_blocks(text: str) -> list[tuple[str, str]]:
    """``(language, body)`` of every fenced code block, read line by line."""
    blocks, lang, body = [], None, []
    for line in text.splitlines():
        if line.startswith("```"):
            if lang is None:
                lang, body = line[3:].strip(), []
            else:
                blocks.append((lang, "\n".join(body) + "\n"))
                lang = None
        elif lang is not None:
            body.append(line)
    return blocks


def readme_python_blocks(text: str = README) -> list[str]:
    return [body for lang, body in _fenced_blocks(text) if lang == "python"]


def readme_commands(text: str = README) -> list[str]:
    """Every ``hexapod-gym …`` / ``python benchmarks/…`` command of the README, in order, without repeats."""
    found = []
    for lang, body in _fenced_blocks(text):
        if lang in ("bash", "sh", "console", ""):
            for line in body.splitlines():
                line = re.sub(r"\s+#.*$", "", line).strip()
                if line.startswith(_PREFIXES):
                    found.append(line)
    prose = "\n".join(line for line in _outside_blocks(text))
    for span in re.findall(r"`([^`]+)`", prose):
        span = " ".join(span.split())  # an inline command may wrap onto the next line
        if span.startswith(_PREFIXES) and "…" not in span:
            found.append(span)
    return list(dict.fromkeys(found))


def _outside_blocks(text: str):
    inside = False
    for line in text.splitlines():
        if line.startswith("```"):
            inside = not inside
        elif not inside:
            yield line


def quick_form(command: str):
    for pattern, form in QUICK_FORMS:
        if re.search(pattern, command):
            return form
    return None


def test_the_readme_has_commands_and_a_python_block():
    cmds = readme_commands()
    assert "hexapod-gym optimize" in cmds and len(readme_python_blocks()) >= 1
    assert any(c.startswith("python benchmarks/paper_reproduction.py --optimum") for c in cmds)


def test_every_readme_command_has_a_quick_form():
    missing = [c for c in readme_commands() if quick_form(c) is None]
    assert not missing, f"README commands without a quick form in tests/test_readme.py: {missing}"
    for c in readme_commands():
        form = quick_form(c)
        if form[0] == "delegated":
            test_file, test_name = form[1].split("::")
            source = (ROOT / test_file).read_text()
            script = re.search(r"benchmarks/(\S+\.py)", c).group(1)
            assert f"def {test_name}(" in source and script in source and "--quick" in source, form


def test_files_named_by_readme_commands_are_versioned():
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode != 0:
        pytest.skip("not a git checkout")
    files = set(tracked.stdout.splitlines())
    for c in readme_commands():
        words = shlex.split(c)
        inputs = [w for w in words[1:] if w.startswith("benchmarks/")]  # scripts and the files they read
        inputs += [words[i + 1] for i, w in enumerate(words[:-1]) if w in ("--file", "--optimum")]
        for path in inputs:
            assert path in files, f"{c!r} names {path}, which is not in the repository"


def _run(argv: list[str], cwd: Path, timeout: float = 300):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    return subprocess.run(argv, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)


def _argv(command: str, tmp: Path, out: Path) -> list[str]:
    _, extra, subs = quick_form(command)
    for old, new in subs.items():
        assert old in command, (command, old)
        command = command.replace(old, new)
    words, more = shlex.split(command), shlex.split(extra.format(tmp=tmp, out=out))
    if "--out" in words and "--out" in more:  # the README's own output (e.g. one that a --resume line reads)
        i = more.index("--out")
        del more[i:i + 2]
    words += more
    if words[0] == "hexapod-gym":
        return [sys.executable, "-m", "hexapod_gym", *words[1:]]
    return [sys.executable, *words[1:]]


@pytest.mark.slow  # every command of the README, each in a process of its own
def test_every_readme_command_and_python_block_runs_in_its_quick_form(tmp_path):
    (tmp_path / "benchmarks").symlink_to(ROOT / "benchmarks")
    jobs = []
    for i, c in enumerate(readme_commands()):
        if quick_form(c)[0] == "run":
            jobs.append((c, _argv(c, tmp_path, tmp_path / f"out{i}")))
    for i, block in enumerate(readme_python_blocks()):
        for old, new in PYTHON_QUICK.items():
            block = block.replace(old, new)
        script = tmp_path / f"readme_block_{i}.py"
        script.write_text(block)
        jobs.append((f"python block {i}", [sys.executable, script.name]))
    assert all(any(old in b for b in readme_python_blocks()) for old in PYTHON_QUICK)
    # a --resume continues a run that another README command starts: those run after the others
    first, then = [j for j in jobs if "--resume" not in j[1]], [j for j in jobs if "--resume" in j[1]]
    done = []
    for batch in (first, then):
        with ThreadPoolExecutor(2) as pool:
            done += list(pool.map(lambda job: (job[0], _run(job[1], tmp_path)), batch))
    failed = [(c, out.stderr.strip().splitlines()[-3:]) for c, out in done if out.returncode != 0]
    assert not failed, failed
    outputs = dict(done)
    assert "initial structure on this set: 12" in outputs["hexapod-gym evaluate --paper-optimum"].stdout
    assert "energy_norm_paper = f_E − 39·slope_deg" in outputs[
        "hexapod-gym validate --paper-optimum --out validation/"].stdout
    quick_start = next(i for i, b in enumerate(readme_python_blocks()) if "minimize(HexapodProblem()" in b)
    best = re.search(r"^(\S+) \{'outer_leg_y_distance'", outputs[f"python block {quick_start}"].stdout, flags=re.M)
    assert float(best.group(1)) < 1000  # the optimiser's best: no evaluation failed (1000) on the workers
    assert (tmp_path / "runs" / "from-code" / "history.csv").exists()  # the main job run from code
    assert (tmp_path / "walk.mp4").stat().st_size > 0 and (tmp_path / "validation" / "validation_tests.csv").exists()


def test_the_readme_s_run_from_code_asks_whole_generations_of_every_phase():
    """The ``RunConfig`` example runs without two-step's short-phase warning: every phase whole generations."""
    import warnings

    from hexapod_gym.app.config import RunConfig
    from hexapod_gym.app.runs import resolve_config
    from optimizers.minimize import build_optimizer

    block = next(b for b in readme_python_blocks() if "RunConfig(" in b)
    call = re.search(r"RunConfig\((.*?)\)\)", block).group(1)
    kwargs = {k: int(v) for k, v in re.findall(r"(budget|population)=(\d+)", call)}
    config = resolve_config(RunConfig(**kwargs))
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        _, opt, _ = build_optimizer(_space_only(), config["optimizer"], config["options"], budget=config["budget"])
    assert all(n % kwargs["population"] == 0 for n in opt.phase_budget.values()), opt.phase_budget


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
