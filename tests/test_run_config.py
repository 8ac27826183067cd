"""``RunConfig``: the main job's options as a value that code builds and the command line parses into."""

from __future__ import annotations

import dataclasses

import pandas as pd
import pytest

from hexapod_gym.app.cli import build_parser, main
from hexapod_gym.app.runs import RunConfig, resolve_config, run_optimization
from optimizers import TIMING_COLUMNS

TINY = dict(budget=6, population=3, seed=2, scenarios=("flat",), measured_cycles=1, executor="serial", quiet=True,
            figures=False)
TINY_ARGS = ["--budget", "6", "--population", "3", "--seed", "2", "--scenario", "flat", "--cycles", "1",
             "--executor", "serial", "--quiet", "--no-figures"]


def test_a_run_config_is_frozen_and_its_defaults_are_unset():
    cfg = RunConfig()
    with pytest.raises(dataclasses.FrozenInstanceError):
        cfg.budget = 5
    assert (cfg.optimizer, cfg.budget, cfg.seed, cfg.scenarios, cfg.figures) == (None, None, None, (), True)


def test_the_command_line_parses_into_the_run_config_code_builds():
    args = build_parser().parse_args(["optimize", *TINY_ARGS])
    assert RunConfig.from_args(args) == RunConfig(**TINY)
    assert resolve_config(RunConfig.from_args(args)) == resolve_config(RunConfig(**TINY))


def test_the_main_job_runs_batched_on_two_threads_by_default(capsys):
    """Unset, the executor is the batched one (one process, each generation stepped together on 2 threads);
    the history it gives is the other executors' (tests/test_optimizers_batches.py)."""
    config = resolve_config(RunConfig())
    assert (config["executor"], config["workers"]) == ("batched", 2)
    assert resolve_config(RunConfig(executor="processes"))["executor"] == "processes"
    with pytest.raises(SystemExit):
        build_parser().parse_args(["optimize", "--help"])
    assert "batched (default" in " ".join(capsys.readouterr().out.split())


@pytest.mark.parametrize("field, value", [
    ("budget", 0), ("budget", 2.5), ("budget", True), ("population", 1), ("workers", 0), ("seed", -1),
    ("seed", 2**32), ("measured_cycles", 101), ("scenarios", "flat"), ("scenarios", ("flat", 3)),
    ("paper", "yes"), ("figures", 1), ("optimizer", ""), ("executor", 3), ("out", ""),
])
def test_a_bad_value_is_refused_naming_the_field(field, value):
    with pytest.raises(ValueError, match=f"RunConfig.{field} must be"):
        RunConfig(**{field: value})


def test_run_optimization_takes_a_run_config():
    with pytest.raises(ValueError, match="run_optimization takes a RunConfig"):
        run_optimization({"budget": 6})


def test_the_main_job_from_code_is_the_main_job_from_the_command_line(tmp_path, capsys):
    summary = run_optimization(RunConfig(**TINY, out=tmp_path / "code"))
    assert main(["optimize", *TINY_ARGS, "--out", str(tmp_path / "cli")]) == 0
    capsys.readouterr()
    code, cli = (pd.read_csv(tmp_path / d / "history.csv").drop(columns=list(TIMING_COLUMNS)) for d in ("code", "cli"))
    pd.testing.assert_frame_equal(code, cli)
    assert summary["n_evaluations"] == 6 and summary["run_dir"] == str(tmp_path / "code")
    assert (tmp_path / "code" / "config.json").read_text() == (tmp_path / "cli" / "config.json").read_text()
