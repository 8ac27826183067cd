"""What the README and the documentation pages show a user to run, and its quick form for the tests.

A Markdown text's commands are its ``hexapod-gym …``, ``python benchmarks/…`` and ``python examples/…`` lines in
shell code blocks, and the same inside inline code spans of its prose (a span holding ``…`` is a pattern, not a
command, and so is one with a placeholder in capitals such as ``RUN_DIR``, a bare ``hexapod-gym`` or a quoted
message such as ``hexapod-gym optimize: error: …``).  The quick
form of a command is the first row of ``QUICK_FORMS`` whose pattern matches it: what is appended or substituted
(small budgets, one measured cycle, ``--quick``), or — for the benchmarks whose quick runs take minutes and have
their own test — which test runs the script in its quick mode.  Every other line of a shell
block must be in ``NOT_RUN`` with the reason it is not run here.

Commands run in a temporary directory with ``benchmarks``, ``examples`` and ``integrations`` linked to the
repository's, so every file a command reads comes from the repository and every output stays in the temporary
directory.
"""

from __future__ import annotations

import os
import re
import shlex
import subprocess
import sys
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
PREFIXES = ("hexapod-gym", "python benchmarks/", "python examples/")

#: command pattern → ("run", what to append, substitutions) or ("delegated", test, reason) or ("optional", module,
#: what to append): run only where ``module`` imports (an extra the dev install does not include).
QUICK_FORMS: list[tuple[str, tuple]] = [
    (r"^hexapod-gym optimize --executor dask://HOST:8786",  # a LocalCluster stands for the scheduler
     ("run", "--budget 8 --cycles 1 --scenario flat --no-figures --quiet --out {out}",
      {"dask://HOST:8786": "dask-local", "--workers 16": "--workers 1"})),
    # a study file fixes the scenarios (--scenario is refused with --study); a resumed run keeps its config
    (r"^hexapod-gym optimize --study\b", ("run", "--budget 8 --cycles 1 --no-figures --quiet --out {out}", {})),
    # an instance fixes its scenarios (--scenario is refused with --instance): its flat-ground form
    (r"^hexapod-gym optimize --instance\b", ("run", "--budget 8 --cycles 1 --no-figures --quiet --out {out}",
                                             {"-eq13": "-flat"})),
    (r"^hexapod-gym optimize --resume run1 --budget 32$", ("run", "--quiet", {"--budget 32": "--budget 12"})),
    (r"^hexapod-gym optimize --resume\b", ("run", "--quiet", {})),
    # a fidelity level sets the scenarios and cycles (the quick form below would conflict with it)
    (r"^hexapod-gym optimize --optimizer mf-halving\b",
     ("run", "--budget 1 --population 3 --executor serial --no-figures --quiet --out {out}", {})),
    (r"^hexapod-gym optimize --fidelity\b", ("run", "--budget 8 --no-figures --quiet --out {out}", {})),
    (r"^hexapod-gym optimize\b", ("run", "--budget 8 --cycles 1 --scenario flat --no-figures --quiet --out {out}", {})),
    (r"^hexapod-gym evaluate\b", ("run", "--cycles 1", {})),
    (r"^hexapod-gym validate\b", ("run", "--quick --workers 1", {})),
    (r"^hexapod-gym render\b", ("run", "--seconds 0.2 --width 64 --height 48 --quiet", {})),
    (r"^hexapod-gym (scenarios|instances|--version|--help)$", ("run", "", {})),
    (r"^hexapod-gym verify\b", ("run", "", {})),  # a few designs: the shipped file as it is
    (r"^python benchmarks/best_known\.py$", ("run", "--out {out}", {})),
    (r"^hexapod-gym export\b", ("run", "--width 64 --height 48", {})),
    (r"^hexapod-gym pareto --resume\b", ("run", "--quiet --no-figures", {})),
    (r"^hexapod-gym pareto --study\b", ("run", "--budget 6 --population 4 --cycles 1 --executor serial --quiet "
                                            "--no-figures --out {out}", {})),
    (r"^hexapod-gym study (init|check)\b", ("run", "", {})),
    # argparse keeps the last --budget/--population given
    (r"^hexapod-gym pareto\b", ("run", "--budget 6 --population 4 --scenario flat --cycles 1 --executor serial "
                                      "--quiet --no-figures --out {out}", {})),
    (r"^python benchmarks/paper_reproduction\.py\b", ("run", "--quick --workers 1 --out {out}", {})),
    (r"^python benchmarks/premises\.py\b", ("run", "--quick --out {out}", {})),
    (r"^python benchmarks/paper_claims\.py$",
     ("delegated", "tests/test_premises.py::test_paper_claims_quick_writes_its_table",
      "the paper's structures, the validation grid and the ratings even in quick mode")),
    (r"^python examples/third_party_plugin\.py$", ("run", "", {})),
    (r"^python examples/co_design\.py\b",
     ("optional", "stable_baselines3", "--quick --out {out}", "the rl extra (torch, stable-baselines3) is not in dev")),
    (r"^python benchmarks/rl_baselines\.py\b",
     ("delegated", "tests/test_rl_examples.py::test_rl_baselines_quick_writes_curves_tables_and_the_morphology_split",
      "trains PPO and SAC on two scenarios × two seeds, even in its quick form")),
    (r"^python benchmarks/rl_tuning\.py\b",
     ("delegated", "tests/test_rl_examples.py::test_an_rl_tuning_run_is_the_same_twice_and_has_its_eleven_points",
      "ten training runs of up to 98 304 steps; its test runs one short SAC run twice")),
    (r"^python benchmarks/rl_body_sets\.py\b",
     ("delegated", "tests/test_rl_bodies.py::test_the_body_sets_command_writes_both_sets",
      "it writes the package's body sets; its test writes three bodies of each elsewhere")),
    (r"^python benchmarks/rl_dataset\.py\b",
     ("delegated", "tests/test_rl_dataset.py::test_the_quick_dataset_loads_back_with_the_built_in_gait_of_each_train_"
      "body", "a dataset in Minari's directory; its test writes the quick one to a temporary one")),
    (r"^python examples/train_residual_ppo\.py\b",
     ("optional", "stable_baselines3", "--quick --out {out}", "the rl extra (torch, stable-baselines3) is not in dev")),
    (r"^python benchmarks/simulation_speed\.py --batch$",
     ("delegated", "tests/test_benchmarks.py::test_simulation_speed_quick", "its quick mode runs the batch rows")),
    (r"^python benchmarks/simulation_speed\.py$",
     ("delegated", "tests/test_benchmarks.py::test_simulation_speed_quick", "its quick mode takes ≈ 30 s of CPU")),
    (r"^python benchmarks/optimizer_comparison\.py$",
     ("delegated", "tests/test_benchmarks.py::test_optimizer_comparison_and_paper_reproduction_quick",
      "several optimisers × 2 seeds even in quick mode")),
    (r"^python benchmarks/main_job_memory\.py\b",
     ("delegated", "tests/test_benchmarks.py::test_main_job_memory_quick_measures_each_executor_and_compares_their_"
      "histories", "two full main jobs; its quick mode runs both modes")),
    (r"^python benchmarks/paper_conventions\.py$",
     ("delegated", "tests/test_benchmarks.py::test_paper_conventions_quick", "a study of every convention variant")),
    (r"^python benchmarks/timestep_convergence\.py$",
     ("delegated", "tests/test_benchmarks.py::test_timestep_convergence_quick", "24 designs at four time steps")),
    (r"^python benchmarks/fidelity_levels\.py$",
     ("delegated", "tests/test_benchmarks.py::test_fidelity_levels_quick", "30 designs at eleven levels")),
    (r"^python benchmarks/mujoco_version_probe\.py --checkouts\b",
     ("delegated", "tests/test_benchmarks.py::test_the_probe_compares_two_checkouts_paired",
      "two checkouts of the package")),
    (r"^python benchmarks/mujoco_version_probe\.py --compare\b",
     ("delegated", "tests/test_benchmarks.py::test_mujoco_version_probe_compares_two_interpreters_paired",
      "two venvs, one per MuJoCo version")),
    (r"^python benchmarks/optuna_pruning\.py\b",
     ("delegated", "tests/test_benchmarks.py::test_optuna_pruning_quick_runs_each_pruner_and_names_its_target",
      "3 pruners × 5 seeds × 40 trials of the full problem")),
    (r"^python benchmarks/pareto_speed\.py\b",
     ("delegated", "tests/test_benchmarks.py::test_pareto_speed_quick_times_both_problems_on_the_same_generation",
      "paired repeats of a 20-design generation")),
    (r"^python benchmarks/install_size\.py\b",
     ("delegated", "tests/test_benchmarks.py::test_install_size_quick_measures_the_checkout_in_a_new_venv",
      "gigabytes of downloads into new venvs")),
    (r"^python benchmarks/multi_fidelity\.py\b",
     ("delegated", "tests/test_benchmarks.py::test_multi_fidelity_quick", "optimisation runs × seeds")),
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

#: Shell lines that are shown but not run by these tests, and why.
NOT_RUN: list[tuple[str, str]] = [
    (r"^python3 -m venv \.venv && \. \.venv/bin/activate && pip install -e '\.\[dev\]'$",
     ".ci/run runs exactly this install on a fresh clone"),
    (r"^python -m pytest$", ".ci/run runs it; these tests are part of it"),
    (r"^python -m pytest -m slow( -n 0)?$", ".ci/run runs it after the default part; these tests are part of it"),
    (r"^pip install torch --index-url https://download\.pytorch\.org/whl/cpu && pip install",
     "PyTorch's own index is not one of the package registries this machine reaches"),
    (r"^pip install -e '\.\[rl\]'$",
     "3.4 GB of downloads from PyPI (PyTorch's CUDA build); the test venv has the rl extra"),
    (r"^dask (scheduler|worker)\b", "a cluster of machines; dask-local stands for it in the optimize line"),
]


def fenced_blocks(text: str) -> list[tuple[str, str]]:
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


def python_blocks(text: str) -> list[str]:
    return [body for lang, body in fenced_blocks(text) if lang == "python"]


def shell_lines(text: str) -> list[str]:
    """Every non-empty line of the shell code blocks, without its trailing comment."""
    out = []
    for lang, body in fenced_blocks(text):
        if lang in ("bash", "sh", "console", "shell"):
            for line in body.splitlines():
                line = re.sub(r"\s+#.*$", "", line).strip()
                if line:
                    out.append(line)
    return out


def commands(text: str) -> list[str]:
    """Every command of ``text`` (see the module docstring), in order, without repeats."""
    found = [line for line in shell_lines(text) if line.startswith(PREFIXES)]
    prose = "\n".join(_outside_blocks(text))
    for span in re.findall(r"`([^`]+)`", prose):
        span = " ".join(span.split())  # an inline command may wrap onto the next line
        placeholder = re.search(r"\b[A-Z][A-Z_]{2,}\b", span)
        # a command's second word is a sub-command, an option or a path (not "optimize:" of a quoted message)
        second = span.split()[1] if " " in span else ""
        shaped = re.fullmatch(r"[a-z][a-z-]*|--[a-z-]+|\S+/\S+", second)
        if span.startswith(PREFIXES) and shaped and "…" not in span and not placeholder:
            found.append(span)
    return list(dict.fromkeys(found))


def unexplained_shell_lines(text: str) -> list[str]:
    """Shell lines that are neither a command with a quick form nor listed in ``NOT_RUN``."""
    return [line for line in shell_lines(text)
            if not (line.startswith(PREFIXES) and quick_form(line) is not None)
            and not any(re.search(p, line) for p, _ in NOT_RUN)]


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


def delegation_problems(cmds: list[str]) -> list[tuple]:
    """Delegated commands whose named test does not exist or does not run the script in its quick mode."""
    bad = []
    for c in cmds:
        form = quick_form(c)
        if form is not None and form[0] == "delegated":
            test_file, test_name = form[1].split("::")
            source = (ROOT / test_file).read_text()
            script = re.search(r"benchmarks/(\S+\.py)", c).group(1)
            if not (f"def {test_name}(" in source and script in source and "--quick" in source):
                bad.append((c, form))
    return bad


def unversioned_inputs(cmds: list[str]) -> list[tuple[str, str]]:
    """Files named by the commands (scripts and the files they read) that are not tracked by git; None outside git."""
    tracked = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if tracked.returncode != 0:
        return None
    files = set(tracked.stdout.splitlines())
    bad = []
    for c in cmds:
        words = shlex.split(c)
        inputs = [w for w in words[1:] if w.startswith(("benchmarks/", "examples/"))]
        inputs += [words[i + 1] for i, w in enumerate(words[:-1]) if w in ("--file", "--optimum")]
        bad += [(c, path) for path in inputs if path not in files]
    return bad


def split_redirect(command: str) -> tuple[str, str | None]:
    """``command > file`` as ``(command, file)``; ``(command, None)`` without a redirection."""
    head, sep, tail = command.partition(" > ")
    return (head.strip(), tail.strip()) if sep else (command, None)


def argv(command: str, out: Path) -> list[str]:
    """The quick form of ``command`` (without its redirection) as an argument vector for this interpreter."""
    command = split_redirect(command)[0]
    form = quick_form(command)
    extra, subs = (form[1], form[2]) if form[0] == "run" else (form[2], {})
    for old, new in subs.items():
        assert old in command, (command, old)
        command = command.replace(old, new)
    words, more = shlex.split(command), shlex.split(extra.format(out=out))
    if "--out" in words and "--out" in more:  # the text's own output (e.g. one that a --resume line reads)
        i = more.index("--out")
        del more[i:i + 2]
    words += more
    if words[0] == "hexapod-gym":
        return [sys.executable, "-m", "hexapod_gym", *words[1:]]
    return [sys.executable, *words[1:]]


def runnable(command: str) -> bool:
    """Whether the quick form runs here (a delegated one runs elsewhere; an optional one needs its module)."""
    form = quick_form(command)
    if form[0] == "run":
        return True
    if form[0] == "optional":
        import importlib.util

        return importlib.util.find_spec(form[1]) is not None
    return False


def link_repository(tmp: Path) -> None:
    for name in ("benchmarks", "examples", "integrations"):
        (tmp / name).symlink_to(ROOT / name)


def run(args: list[str], cwd: Path, timeout: float = 300, stdout_to: str | None = None):
    """Run ``args`` in ``cwd``; with ``stdout_to``, its standard output is also written to that file (``> file``)."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT), os.environ.get("PYTHONPATH", "")]))
    done = subprocess.run(args, cwd=cwd, capture_output=True, text=True, timeout=timeout, env=env)
    if stdout_to is not None:
        (cwd / stdout_to).write_text(done.stdout)
    return done


def run_jobs(jobs: list[tuple[str, list[str]]], cwd: Path) -> dict:
    """``{name: CompletedProcess}`` of jobs ``(name, argv)``, two at a time, in three rounds: the commands whose
    output a redirection keeps (a file the others read), then the rest, then those that ``--resume`` a run."""
    def round_of(job):
        return 0 if split_redirect(job[0])[1] else 2 if "--resume" in job[1] else 1

    done = {}
    for r in range(3):
        batch = [j for j in jobs if round_of(j) == r]
        with ThreadPoolExecutor(2) as pool:
            results = pool.map(lambda job: run(job[1], cwd, stdout_to=split_redirect(job[0])[1]), batch)
            done.update(zip([j[0] for j in batch], results))
    return done
