"""Tracked text speaks to users: no words about how the project was developed, and the user-facing facts hold.

``FORBIDDEN`` are phrases that only make sense to the people who built the project (a document users do not have,
a stage of the work, a particular machine's state); every tracked text file is searched for them.  The other tests
check statements of the documentation and the help texts against the code they describe.
"""

from __future__ import annotations

import re
import subprocess
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]

#: phrase pattern → what it is
FORBIDDEN = {
    r"\bSPEC\b": "a specification users do not have (STATE_SPEC and the like are names, not this)",
    r"\b[Tt]his stop\b|\b[Pp]revious stop\b|\b[Tt]hat stop\b": "a stage of the work",
    r"\b[Ss]top ?\d+\b|\bstop\d+_": "a numbered stage of the work",
    r"\b[Ii]ssue \d+\b": "the project's own issue numbers",
    r"\bquiet machine\b|\bunder load\b": "the state of a particular machine",
    r"\btwo models ago\b": "the project's history",
}
#: binary files and files whose text is data written by others (the paper's numbers, a third party's format)
_SKIP_SUFFIXES = {".png", ".jpg", ".sqlite", ".parquet", ".dat", ".gz"}


def _tracked_text_files():
    out = subprocess.run(["git", "ls-files"], cwd=ROOT, capture_output=True, text=True)
    if out.returncode != 0:
        pytest.skip("not a git checkout")
    for name in out.stdout.splitlines():
        path = ROOT / name
        if path.suffix in _SKIP_SUFFIXES or not path.is_file() or path == Path(__file__).resolve():
            # this file names the phrases (its samples show what each pattern is for)
            continue
        try:
            yield name, path.read_text(encoding="utf-8")
        except UnicodeDecodeError:
            continue


def test_no_tracked_text_speaks_of_the_development_process():
    found = []
    for name, text in _tracked_text_files():
        for pattern, why in FORBIDDEN.items():
            for m in re.finditer(pattern, text):
                line = text.count("\n", 0, m.start()) + 1
                found.append(f"{name}:{line}: {m.group(0)!r} ({why})")
    assert not found, "\n".join(found[:40])


def test_the_forbidden_patterns_find_what_they_are_for():
    samples = ["as SPEC §2 says", "measured this stop", "on the previous stop's step", "stop17_runs/", "stop 16",
               "see issue 15", "on the quiet machine", "measured under load", "two models ago"]
    for s in samples:
        assert any(re.search(p, s) for p in FORBIDDEN), s
    for s in ["STATE_SPEC", "_SPEC_ACCESSOR", "a non-stop run", "stop_points.py", "nevergrad issue #1612"]:
        assert not any(re.search(p, s) for p in FORBIDDEN), s


# ---------------------------------------------------------------------------------------------- the env's help
def test_the_env_docstring_states_the_true_defaults():
    import inspect

    from hexapod_gym import Scenario, SzabadkaEnv
    from hexapod_gym.constants import DEFAULT_CONSTANTS

    doc = inspect.getdoc(SzabadkaEnv)
    rows = dict(re.findall(r"^\| ``(\w+)``\s*\| ([^|]+?)\s*\|", doc, flags=re.M))
    assert float(rows["friction"]) == Scenario().friction == DEFAULT_CONSTANTS.friction.foot_ground
    assert float(rows["cycle_period_s"]) == DEFAULT_CONSTANTS.simulation.cycle_period_s
    assert float(rows["measured_cycles"]) == DEFAULT_CONSTANTS.simulation.measured_cycles
    sig = inspect.signature(SzabadkaEnv.__init__).parameters
    assert float(rows["action_scale"]) == sig["action_scale"].default
    rate_khz = 1 / DEFAULT_CONSTANTS.simulation.timestep / 1000
    assert f"{rate_khz:g} kHz on the default" in doc
    assert not re.search(r"\d+(\.\d+)? MB|≈ \d+ ms", doc)  # no measurements in the help


# ---------------------------------------------------------------------------------------------- validate's note
def _result(mean_same: bool, median_same: bool):
    import pandas as pd

    from hexapod_gym.validation import ValidationResult

    rows = []
    for name, shift in (("energy", 0.0), ("energy_norm_paper", 5.0), ("energy_norm_fitted", 2.0)):
        rows.append(dict(objective=name, mean_original=10.0 + (0 if mean_same else shift),
                         mean_candidate=8.0 + (0 if mean_same else shift),
                         median_original=9.0 + (0 if median_same else shift),
                         median_candidate=7.0 + (0 if median_same else shift)))
    return ValidationResult(pd.DataFrame(), pd.DataFrame(rows), 10.0, np.ones(3, bool))


def test_validate_says_what_its_energy_norm_rows_share_with_the_energy_row():
    from hexapod_gym.app.cli import _VALIDATE_ROWS, _energy_norm_note

    assert "only their means differ" not in _VALIDATE_ROWS
    assert "means equal the energy's" in _energy_norm_note(_result(mean_same=True, median_same=False))
    assert "medians differ" in _energy_norm_note(_result(mean_same=True, median_same=False))
    assert "means and medians equal" in _energy_norm_note(_result(mean_same=True, median_same=True))
    assert "shifted by the slope term" in _energy_norm_note(_result(mean_same=False, median_same=False))


def test_validate_on_a_symmetric_pair_of_slopes_prints_that_the_means_agree(capsys, monkeypatch):
    from hexapod_gym import Scenario, paper_optimum
    from hexapod_gym.fitness import EvaluationSettings
    from hexapod_gym.validation import validate

    res = validate(paper_optimum(), scenarios=(Scenario(slope_deg=-10), Scenario(slope_deg=10)),
                   settings=EvaluationSettings(measured_cycles=1))
    from hexapod_gym.app.cli import _energy_norm_note

    rows = res.tests.set_index("objective")
    assert rows.loc["energy_norm_paper", "mean_original"] == pytest.approx(rows.loc["energy", "mean_original"])
    assert re.search(r"means( and medians)? equal the energy's", _energy_norm_note(res))


# ---------------------------------------------------------------------------------------------- the comparison
def _comparison():
    import importlib.util

    spec = importlib.util.spec_from_file_location("optimizer_comparison", ROOT / "benchmarks" /
                                                  "optimizer_comparison.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_the_comparison_help_lists_every_optimiser_it_runs(capsys):
    comparison = _comparison()
    with pytest.raises(SystemExit):
        comparison.main(["--help"])
    text = " ".join(capsys.readouterr().out.split())
    for name in comparison.DEFAULT_OPTIMIZERS:
        assert name in text, name


def test_the_comparison_reports_the_true_initial_value_not_its_first_sample(tmp_path):
    import pandas as pd

    from hexapod_gym import EvaluationSettings
    from hexapod_gym.app.problem import HexapodProblem

    comparison = _comparison()
    one = EvaluationSettings(measured_cycles=1)
    assert comparison.initial_fitness(HexapodProblem(["flat"], one)) == pytest.approx(3.0, abs=1e-12)
    assert comparison.initial_fitness(HexapodProblem([("flat", 2.0), "uphill15"], one)) == pytest.approx(9.0)
    # runs whose first sample is the clipped initial point (2.6 here), as the searches start from it
    runs = pd.DataFrame([dict(optimizer="pso", seed=s, evaluation=e, fitness=f, best_so_far=min(2.6, f))
                         for s in (0, 1) for e, f in enumerate((2.6, 2.7, 2.4, 2.3))])
    text = comparison.report(runs, tmp_path, 4, {"problem": "flat", "seeds": [0, 1], "workers": 1,
                                                "initial_fitness": 3.0, "command": "x"})
    assert "the initial structure scores 3)" in text and "scores 12" not in text
    assert (tmp_path / "fixed_budget.png").stat().st_size > 0


def test_the_convergence_figure_says_the_search_starts_from_the_clipped_initial_structure(tmp_path, monkeypatch):
    import pandas as pd

    from hexapod_gym import plots

    labels = []
    real = plots.pyplot

    def spying():
        plt = real()
        original = plt.subplots

        def subplots(*a, **k):
            fig, ax = original(*a, **k)
            monkeypatch.setattr(ax, "axhline", lambda *x, **kw: labels.append(kw.get("label")))
            return fig, ax

        monkeypatch.setattr(plt, "subplots", subplots)
        return plt

    monkeypatch.setattr(plots, "pyplot", spying)
    plots.plot_convergence(pd.DataFrame({"fitness": [10.4, 9.0, 8.0]}), tmp_path / "c.png", initial_fitness=12.0)
    assert labels and "12" in labels[0] and "clipped into the box" in labels[0]


# ---------------------------------------------------------------------------------------------- export
def test_the_exported_model_holds_no_gait_so_stepped_alone_it_sinks():
    """What the export page and ``hexapod-gym export`` say: without the Python gait the robot does not stand."""
    import mujoco

    from hexapod_gym import Morphology
    from hexapod_gym.export import to_mjcf

    model = mujoco.MjModel.from_xml_string(to_mjcf(Morphology()))
    data = mujoco.MjData(model)
    mujoco.mj_forward(model, data)
    start = float(data.qpos[2])
    mujoco.mj_step(model, data, nstep=int(2.0 / model.opt.timestep))  # two seconds, every control at 0
    assert np.all(data.ctrl == 0) and data.qpos[2] < 0.5 * start
