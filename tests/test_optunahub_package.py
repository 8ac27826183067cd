"""The OptunaHub benchmark package (``integrations/optunahub/benchmarks/hexapod``): its layout, and that OptunaHub
loads it and runs a trial on a cheap instance."""

from __future__ import annotations

import re
from pathlib import Path

import pytest

optuna = pytest.importorskip("optuna")
optunahub = pytest.importorskip("optunahub")

ROOT = Path(__file__).resolve().parents[1] / "integrations" / "optunahub"
PACKAGE = ROOT / "benchmarks" / "hexapod"


def test_layout_and_front_matter():
    for name in ("__init__.py", "README.md", "LICENSE", "example.py"):
        assert (PACKAGE / name).is_file(), name
    readme = (PACKAGE / "README.md").read_text()
    front = re.match(r"---\n(.*?)\n---\n", readme, re.S)
    assert front is not None
    keys = {line.split(":", 1)[0] for line in front.group(1).splitlines()}
    assert {"author", "title", "description", "tags", "optuna_versions", "license"} <= keys
    for header in ("## Abstract", "## APIs", "## Installation", "## Example"):
        assert header in readme


def test_loads_and_runs_a_trial_on_a_cheap_instance():
    module = optunahub.load_local_module(package="benchmarks/hexapod", registry_root=str(ROOT))
    problem = module.Problem("pair-flat", measured_cycles=1, constraints=True)
    assert isinstance(problem, optunahub.benchmarks.BaseProblem)
    assert "full19-eq13" in problem.available_instances
    study = optuna.create_study(directions=problem.directions, sampler=optuna.samplers.RandomSampler(seed=0))
    study.enqueue_trial({n: float(v) for n, v in zip(problem.problem.space.names, problem.problem.space.x0)})
    study.optimize(problem, n_trials=1)
    trial = study.trials[0]
    assert trial.value == 3.0  # the initial structure on flat ground (Eq. 12)
    assert set(trial.constraints) == set(problem.problem.constraint_names)
    assert all(v <= 0 for v in trial.constraints.values())
