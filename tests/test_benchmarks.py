"""Every benchmark script runs end to end in its quick mode (the numbers are judged in the reports)."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pandas as pd
import pytest

from hexapod_gym.constants import DEFAULT_CONSTANTS

pytestmark = pytest.mark.slow  # benchmark scripts: python -m pytest -m slow

BENCH = Path(__file__).resolve().parents[1] / "benchmarks"


def _bench_module(name: str):
    """The benchmark script ``benchmarks/<name>.py`` as a module (its sibling imports, e.g. ``provenance``, found)."""
    import importlib

    sys.path.insert(0, str(BENCH))
    try:
        return importlib.import_module(name)
    finally:
        sys.path.remove(str(BENCH))


def _every_optimizer_on_seeds_0_to_4(final: pd.DataFrame, optimizers) -> None:
    """A comparison's ``final.csv`` holds one run of each optimiser (and no other) on each of the seeds 0–4."""
    assert sorted(set(final.optimizer)) == sorted(optimizers) and len(final) == 5 * len(optimizers)
    assert all(sorted(s) == [0, 1, 2, 3, 4] for _, s in final.groupby("optimizer").seed)


def _run(script, *args, cwd):
    done = subprocess.run([sys.executable, str(BENCH / script), *args], capture_output=True, text=True,
                          timeout=600, cwd=cwd)
    assert done.returncode == 0, done.stderr[-2000:]
    return done.stdout


def test_simulation_speed_quick(tmp_path):
    out = tmp_path / "speed.csv"
    text = _run("simulation_speed.py", "--quick", "--out", str(out), cwd=tmp_path)
    table = pd.read_csv(out).set_index("metric")
    for metric in ("simulate_over_raw_replay[slope+0]", "env_step_over_raw_replay[slope+30]",
                   "env_step_with_frame_over_raw_replay[slope-30]",
                   "three_scenario_set_s", "model_build_s", "peak_rss_mb", "peak_rss_mb[rollout]",
                   "evaluations_per_s[processesx2]",
                   "evaluations_per_s[dask-localx2]"):
        assert table.loc[metric, "median"] > 0, metric
    assert "three_scenario_set_s" in text
    # the batch rows: batched evaluation against its limit, the vector envs (all measured in one run)
    for metric in ("evaluations_per_s[generation4:serialx1]", "evaluations_per_s[generation4:batchedx2]",
                   "evaluations_per_s[generation4:processesx2]", "peak_rss_mb[generation4:processesx2]",
                   "raw_rollout_steps_per_s[generation4:threads2]", "ratio[generation4:batchedx2/limit threads2]",
                   "vector_steps_per_s[N2:nativex2]", "ratio[vector N2:nativex2/raw threads2]"):
        assert table.loc[metric, "median"] > 0, metric
    assert table.loc["identical_fitness[generation4:all executors]", "median"] == 1.0


def test_batch_paired_gives_each_backend_s_rate_and_checks_they_agree(tmp_path):
    """``batch_paired.py POINTS REPEATS KINDS`` (the tool for comparing two versions): one JSON line
    with a rate per backend and repeat, the 2-thread raw rollout, and the fitnesses every backend agreed on."""
    import json

    out = json.loads(_run("batch_paired.py", "1", "1", "serial:1,batched:2", cwd=tmp_path).strip().splitlines()[-1])
    (rep,) = out["reps"]
    assert set(rep) == {"serialx1", "batchedx2", "raw2"} and min(rep.values()) > 0
    assert out["points"] == 1 and len(out["fitness"]) == 1 and out["steps"] > 0


def test_main_job_memory_quick_measures_each_executor_and_compares_their_histories(tmp_path):
    """``main_job_memory.py --quick``: a tiny main job on batched and on processes, the summed memory of each
    run's process tree (processes: its workers' too), and one history for both."""
    text = _run("main_job_memory.py", "--quick", "--out", str(tmp_path / "m"), cwd=tmp_path)
    runs = pd.read_csv(tmp_path / "m" / "runs.csv")
    assert list(runs.executor) == ["batched", "processes"] and (runs.budget == 12).all()
    assert (runs.peak_mb > 50).all() and (runs.wall_s > 0).all()
    assert runs.history_sha256.nunique() == 1 and "same history (without its time columns): yes" in text
    samples = pd.read_csv(tmp_path / "m" / "samples.csv")
    assert list(samples.columns) == ["run", "executor", "t_s", "rss_mb"] and set(samples.run) == {0, 1}
    # paired: a generation of a history evaluated again on both executors, b, p, p, b, each the history's fitness
    from hexapod_gym.app.runs import RunConfig, run_optimization

    run_optimization(RunConfig(budget=12, population=4, scenarios=("flat",), measured_cycles=1, executor="serial",
                               quiet=True, figures=False, out=tmp_path / "run"))
    text = _run("main_job_memory.py", "--quick", "--paired", str(tmp_path / "run" / "history.csv"),
                "--generations", "1", "--out", str(tmp_path / "p"), cwd=tmp_path)
    table = pd.read_csv(tmp_path / "p" / "paired.csv")
    assert list(table.executor) == ["batched", "processes", "processes", "batched"]
    assert table.same_fitness_as_history.all() and (table.seconds > 0).all() and "median batched/processes" in text
    # the report re-made from the runs, against the same problem's history run serially: the same history
    text = _run("main_job_memory.py", "--report-from", str(tmp_path / "m"), "--reference",
                str(tmp_path / "run" / "history.csv"), "--out", str(tmp_path / "r"), cwd=tmp_path)
    assert "on the columns both have: yes" in text and "this report re-made from them" in text


def test_optimizer_comparison_and_paper_reproduction_quick(tmp_path):
    cmp = tmp_path / "cmp"
    text = _run("optimizer_comparison.py", "--quick", "--quiet", "--out", str(cmp), cwd=tmp_path)
    assert "Final best fitness" in text and "win rate" in text
    for f in ("runs.csv", "final.csv", "report.md", "fixed_budget.png", "ecdf.png", "win_rates.csv", "ert.csv"):
        assert (cmp / f).exists(), f
    runs = pd.read_csv(cmp / "runs.csv")
    assert set(runs.optimizer) == {"pso", "cmaes", "ga", "two-step", "random", "ng:NGOpt", "ng:DE",
                                   "optuna:TPESampler", "optuna:CmaEsSampler", "cga"}
    assert runs.feasible.isin([0.0, 1.0]).all()  # every evaluation says whether it held the premises
    table = pd.read_csv(cmp / "final_table.csv", index_col=0)
    best = runs.loc[runs.groupby(["optimizer", "seed"]).fitness.idxmin()]
    assert np.allclose(table["best feasible"].sort_index(), best.groupby("optimizer").feasible.mean().sort_index())
    assert (runs.groupby(["optimizer", "seed"]).size() == 10).all()
    assert (runs.groupby(["optimizer", "seed"]).best_so_far.apply(lambda s: s.is_monotonic_decreasing)).all()
    # the IOHanalyzer export follows IOHanalyzer's reader's rules, and holds every run's best
    from optimizers.integrations.ioh import read_analyzer_data

    ioh_data = read_analyzer_data(cmp / "iohprofiler")
    assert set(ioh_data.dim) == {19} and len(list((cmp / "iohprofiler").glob("*/*.json"))) == 10
    logged = ioh_data.groupby(["algorithm", "run"]).raw_y.min()
    final = pd.read_csv(cmp / "final.csv").set_index(["optimizer", "seed"]).best_so_far
    assert np.allclose(logged.to_numpy(), final.to_numpy(), rtol=1e-9)

    rep = tmp_path / "repro"
    text = _run("paper_reproduction.py", "--quick", "--comparison", str(cmp), "--out", str(rep), cwd=tmp_path)
    assert "Table 8 analog" in text and "paired t-tests" in text
    t8 = pd.read_csv(rep / "table8.csv")
    assert list(t8.structure) == ["initial", "paper_two_step_120x40", "ours"]
    assert abs(t8.fitness.iloc[0] - 12.0) < 1e-9
    assert (rep / "validation.png").exists()


def test_robustness_sweep_and_cycle_period_quick(tmp_path):
    text = _run("robustness_sweep.py", "--quick", cwd=tmp_path)
    assert "20 morphologies" in text and "PROBLEM" not in text
    text = _run("choose_cycle_period.py", "--lo", "1.05", "--hi", "1.15", cwd=tmp_path)
    assert f"chosen cycle period: {DEFAULT_CONSTANTS.simulation.cycle_period_s:g} s" in text


def test_paper_conventions_quick(tmp_path):
    text = _run("paper_conventions.py", "--quick", "--out", str(tmp_path / "study"), cwd=tmp_path)
    row = pd.read_csv(tmp_path / "study" / "study.csv").set_index("variant").loc["defaults"]
    assert -1.0 <= row["rho"] <= 1.0 and row["signs"] in (0, 1, 2, 3) and row["fE0"] > 0
    assert 0.0 <= row["sat"] <= 1.0 and 0.0 <= row["lift"] <= 1.0 and row["slip"] >= 0.0
    assert "| defaults |" in text


def test_convergence_rate_stability_ranks_the_parameters_that_drive_the_fitness(tmp_path):
    """A history whose fitness is the distance of two parameters to their best values: those two rank first, in
    every bootstrap resample."""
    import numpy as np

    from hexapod_gym.morphology import PARAMETERS

    rng = np.random.default_rng(0)
    lo, hi = np.array([p.lower for p in PARAMETERS]), np.array([p.upper for p in PARAMETERS])
    u = rng.random((120, 19))
    frame = pd.DataFrame(lo + u * (hi - lo), columns=[p.name for p in PARAMETERS])
    frame["fitness"] = 5 * np.abs(u[:, 3] - 0.2) + 2 * np.abs(u[:, 11] - 0.7) + 0.01 * rng.random(120)
    frame["phase"] = "pilot"
    frame.to_csv(tmp_path / "history.csv", index=False)
    text = _run("paper_conventions.py", "--cr", str(tmp_path / "history.csv"), cwd=tmp_path)
    import json

    report = json.loads(text)[str(tmp_path / "history.csv")]
    assert report["ranking"][:2] == [PARAMETERS[3].name, PARAMETERS[11].name]
    assert report["bootstrap_top_shared_median"] >= 8 or report["bootstrap_rho_median"] > 0.3


def test_timestep_convergence_quick(tmp_path):
    """The quick study: the finest step deviates from itself by nothing; the 1 ms step makes the paper's final
    structure's stiff feet hop on flat ground (unloaded mid-stance samples), the default step does not."""
    _run("timestep_convergence.py", "--quick", "--out", str(tmp_path / "ts"), cwd=tmp_path)
    summary = pd.read_csv(tmp_path / "ts" / "summary.csv").set_index("timestep_ms")
    assert list(summary.index) == [1.0, 0.5]
    assert summary.loc[0.5, "max_abs_deviation"] == 0.0 and summary.loc[1.0, "max_abs_deviation"] > 0.0
    assert summary.loc[1.0, "final_flat_unloaded_stance_fraction"] > 0.05
    assert summary.loc[DEFAULT_CONSTANTS.simulation.timestep * 1e3, "final_flat_unloaded_stance_fraction"] == 0.0
    assert len(pd.read_csv(tmp_path / "ts" / "designs.csv")) == 2


def test_the_shipped_optimizer_comparison_is_one_consistent_run():
    """The documentation's comparison report is ``benchmarks/reference/optimizer_comparison/``: its IOHprofiler
    export reads by IOHanalyzer's rules and holds each run's best (every default optimiser × 5 seeds), which is
    the run's final in ``final.csv``, whose per-optimiser median is ``final_table.csv``'s."""
    from optimizers.integrations.ioh import read_analyzer_data

    DEFAULT_OPTIMIZERS = _bench_module("optimizer_comparison").DEFAULT_OPTIMIZERS
    ref = BENCH / "reference" / "optimizer_comparison"
    final = pd.read_csv(ref / "final.csv")
    _every_optimizer_on_seeds_0_to_4(final, DEFAULT_OPTIMIZERS)
    ioh_data = read_analyzer_data(ref / "iohprofiler")
    assert set(ioh_data.dim) == {19} and (ioh_data.groupby(["algorithm", "run"]).evaluations.max() == 600).all()
    logged = ioh_data.groupby(["algorithm", "run"]).raw_y.min().sort_index()
    want = final.assign(algorithm=final.optimizer).sort_values(["algorithm", "seed"]).best_so_far
    assert np.allclose(logged.to_numpy(), want.to_numpy(), rtol=1e-9)
    table = pd.read_csv(ref / "final_table.csv", index_col=0)
    assert np.allclose(table["median"].sort_index(), final.groupby("optimizer").best_so_far.median().sort_index())


def test_the_shipped_pareto_comparison_is_one_consistent_run():
    """The documentation's multi-objective comparison is ``benchmarks/reference/pareto/comparison/``: every default
    optimiser × 5 seeds, made on the pinned MuJoCo; ``final_table.csv`` is ``final.csv``'s per-optimiser
    statistics, the ERT targets are fractions of its best run, the attainment and ERT tables and the anytime figure
    cover every optimiser, and the reference designs are normalised by the initial structure."""
    import mujoco

    cmp = _bench_module("pareto_comparison")
    ref = BENCH / "reference" / "pareto" / "comparison"
    final = pd.read_csv(ref / "final.csv")
    _every_optimizer_on_seeds_0_to_4(final, cmp.DEFAULT_OPTIMIZERS)
    table = pd.read_csv(ref / "final_table.csv", index_col=0).sort_index()
    by = final.groupby("optimizer").hypervolume
    assert np.allclose(table["median"], by.median().sort_index()) and np.allclose(table["best"], by.max().sort_index())
    assert (table["runs"] == 5).all()
    ert = pd.read_csv(ref / "ert.csv", index_col=0)
    assert sorted(ert.index) == sorted(cmp.DEFAULT_OPTIMIZERS)
    targets = [float(t) for t in ert.columns]
    assert np.allclose(targets, [f * final.hypervolume.max() for f in cmp.TARGET_FRACTIONS], rtol=1e-3)
    attainment = pd.read_csv(ref / "attainment.csv", index_col=0)
    assert sorted(attainment.index) == sorted(cmp.DEFAULT_OPTIMIZERS) and (attainment.attains_initial == 1.0).all()
    from hexapod_gym.app.pareto_run import reference_designs

    references = pd.read_csv(ref / "references.csv").set_index("design")
    assert list(references.index) == list(reference_designs()) and (references.loc["initial"] == 1.0).all()
    report = (ref / "report.md").read_text()
    major_minor = ".".join(mujoco.__version__.split(".")[:2])
    assert f", MuJoCo {major_minor}." in report and "command: `python benchmarks/pareto_comparison.py" in report
    assert "](anytime.png)" in report and (ref / "anytime.png").stat().st_size > 10_000


def test_best_known_takes_the_best_run_of_a_comparison_on_the_paper_s_problem(tmp_path):
    """``best_known.py --comparison DIR``: the best design of the comparison's runs becomes a row, with its run's
    optimiser, seed and budget, and ``verify`` confirms it; a comparison on another problem is refused."""
    from hexapod_gym.app.best_known import read_claims, verify

    cmp = tmp_path / "cmp"
    _run("optimizer_comparison.py", "--optimizers", "random", "--seeds", "2", "--budget", "2", "--popsize", "2",
         "--workers", "1", "--quiet", "--out", str(cmp), cwd=tmp_path)
    out = tmp_path / "best_known.csv"
    _run("best_known.py", "--comparison", str(cmp), "--out", str(out), cwd=tmp_path)
    finals = pd.read_csv(cmp / "final.csv")
    found = [c for _, c in read_claims(out) if c.budget == 2]
    assert len(found) == 1 and found[0].fitness == finals.best_so_far.min()
    seed = int(finals.loc[finals.best_so_far.idxmin(), "seed"])
    assert found[0].how_found.startswith(f"random (population 2), seed {seed},")
    assert all(v.confirmed for v in verify(out))
    quick = tmp_path / "quick"
    _run("optimizer_comparison.py", "--quick", "--optimizers", "random", "--quiet", "--out", str(quick), cwd=tmp_path)
    done = subprocess.run([sys.executable, str(BENCH / "best_known.py"), "--comparison", str(quick), "--out",
                           str(tmp_path / "x.csv")], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode != 0 and "was not run on HexapodProblem()" in done.stderr
    assert "Traceback" not in done.stderr and not (tmp_path / "x.csv").exists()


def test_behaviour_hashes_quick_hashes_what_it_says(tmp_path):
    """``behaviour_hashes.py --quick``: a JSON of SHA-256 digests; its trace digest is that of ``simulate``'s trace
    computed here, and a second run gives the same digests (the behaviour it fingerprints is deterministic)."""
    import json

    behaviour_hashes = _bench_module("behaviour_hashes")
    from hexapod_gym import simulate

    _run("behaviour_hashes.py", "--quick", "--out", str(tmp_path / "a.json"), cwd=tmp_path)
    _run("behaviour_hashes.py", "--quick", "--out", str(tmp_path / "b.json"), cwd=tmp_path)
    a, b = (json.loads((tmp_path / f"{n}.json").read_text()) for n in "ab")
    assert a == b and len(a) >= 6 and all(len(v) == 64 and int(v, 16) >= 0 for v in a.values())
    assert a["trace/initial/flat"] == behaviour_hashes.trace_digest(simulate(measured_cycles=1))
    assert a["trace/initial/flat"] != behaviour_hashes.trace_digest(simulate(measured_cycles=1, driver="pwm"))


def test_pareto_speed_quick_times_both_problems_on_the_same_generation(tmp_path):
    import json

    _run("pareto_speed.py", "--quick", "--out", str(tmp_path), cwd=tmp_path)
    summary = json.loads((tmp_path / "pareto_speed.json").read_text())
    assert summary["same_fitness"] is True and len(summary["ratios"]) == 1
    assert len(summary["times_s"]["scalar"]) == len(summary["times_s"]["vector"]) == 2
    assert "raw `mj_step` rate" in (tmp_path / "report.md").read_text()


def test_fidelity_levels_quick(tmp_path):
    """The quick table: each level against the reference on the same designs; a completed flat run at a step costs
    its protocol's time over the step, so the steps' ratio to the reference is the steps' ratio."""
    _run("fidelity_levels.py", "--quick", "--out", str(tmp_path / "fid"), cwd=tmp_path)
    summary = pd.read_csv(tmp_path / "fid" / "summary.csv").set_index("level")
    designs = pd.read_csv(tmp_path / "fid" / "designs.csv")
    assert list(summary.index) == ["discrete 1 ms", "discrete 2 ms"]
    assert designs.groupby("level").design.nunique().eq(4).all()
    for level, step_ms in (("discrete 1 ms", 1.0), ("discrete 2 ms", 2.0)):
        assert summary.loc[level, "steps_ratio_to_reference"] == pytest.approx(0.25 / step_ms)
        assert -1 <= summary.loc[level, "spearman_all"] <= 1 and summary.loc[level, "median_abs_deviation"] > 0
    assert "| discrete 2 ms |" in (tmp_path / "fid" / "report.md").read_text()


def test_multi_fidelity_quick(tmp_path):
    """The quick comparison: each strategy's run, its physics steps the history's and the screening's."""
    _run("multi_fidelity.py", "--quick", "--out", str(tmp_path / "mf"), cwd=tmp_path)
    runs = pd.read_csv(tmp_path / "mf" / "runs.csv").set_index("strategy")
    assert set(runs.index) == {"main-job", "mf-halving"}
    assert runs.loc["main-job", "screening_physics_steps"] == 0 < runs.loc["mf-halving", "screening_physics_steps"]
    assert (runs.physics_steps > runs.screening_physics_steps).all() and (runs.evaluations == 5).all()
    assert set(runs.stopped) == {"evaluation budget"}  # the quick runs have no physics-step budget
    # run again on the same --out: every run is kept, not re-run, and the table is the same
    again = _run("multi_fidelity.py", "--quick", "--out", str(tmp_path / "mf"), cwd=tmp_path)
    assert again.count("kept from") == 2
    pd.testing.assert_frame_equal(pd.read_csv(tmp_path / "mf" / "runs.csv").set_index("strategy"), runs)
    # other settings on the same --out are refused, naming what to do
    done = subprocess.run([sys.executable, str(BENCH / "multi_fidelity.py"), "--quick", "--budget", "4", "--out",
                           str(tmp_path / "mf")], capture_output=True, text=True, timeout=600, cwd=tmp_path)
    assert done.returncode != 0 and "under other settings" in done.stderr and "Traceback" not in done.stderr


def test_multi_fidelity_stops_a_run_at_its_physics_step_budget(tmp_path):
    """A run stops after the generation whose physics steps (history and screening) reach the cost budget."""
    _run("multi_fidelity.py", "--quick", "--step-budget", "1", "--out", str(tmp_path), cwd=tmp_path)
    gens = pd.read_csv(tmp_path / "generations.csv")
    assert gens.groupby("strategy").size().eq(1).all()  # one generation each: its steps passed 1
    runs = pd.read_csv(tmp_path / "runs.csv")
    assert set(runs.stopped) == {"physics-step budget"} and (runs.evaluations < 5).all()
    assert "physics steps reach 1 " in (tmp_path / "report.md").read_text()


def test_the_shipped_multi_fidelity_report_is_the_protocol_s_full_run():
    """``benchmarks/reference/multi_fidelity/``: both strategies on all 5 seeds under the default settings (the main
    job's final fitness as target, its whole run's physics steps as the cost budget), and ``runs.csv`` is the table
    the per-generation record gives."""
    multi_fidelity = _bench_module("multi_fidelity")
    ref = BENCH / "reference" / "multi_fidelity"
    settings = json.loads((ref / "settings.json").read_text())
    summary = json.loads((multi_fidelity.MAIN_JOB / "summary.json").read_text())
    history = pd.read_csv(multi_fidelity.MAIN_JOB / "history.csv")
    assert settings["target"] == summary["best_fitness"] and settings["budget"] == summary["budget"]
    assert settings["step_budget"] == int(history["physics_steps"].sum())
    assert settings["strategies"] == {k: list(v) for k, v in multi_fidelity.strategies(False, 2).items()}
    gens = pd.read_csv(ref / "generations.csv")
    assert sorted(gens.groupby(["strategy", "seed"]).groups) == [(s, k) for s in ("main-job", "mf-halving")
                                                                 for k in range(5)]
    made = multi_fidelity.runs_table(gens, settings["target"], settings["budget"], settings["step_budget"])
    runs = pd.read_csv(ref / "runs.csv")
    runs = runs[runs.strategy != "main-job (shipped history)"].reset_index(drop=True)
    pd.testing.assert_frame_equal(made, runs, check_dtype=False)
    assert ((runs.stopped == "target") == runs.reached).all()
    assert (runs[~runs.reached].physics_steps >= settings["step_budget"]).all()  # stopped by cost, not cut short


def test_optuna_pruning_quick_runs_each_pruner_and_names_its_target(tmp_path):
    _run("optuna_pruning.py", "--quick", "--out", str(tmp_path), cwd=tmp_path)
    summary = pd.read_csv(tmp_path / "summary.csv")
    assert list(summary["pruner"]) == ["none", "halving", "hyperband"]
    trials = pd.read_csv(tmp_path / "trials.csv")
    assert (trials["physics_steps"] > 0).all() and set(trials["state"]) <= {"COMPLETE", "PRUNED"}
    assert (summary["target"] == summary.loc[summary.pruner == "none", "best"].iloc[0]).all()


def test_mujoco_version_probe_compares_two_interpreters_paired(tmp_path):
    _run("mujoco_version_probe.py", "--compare", sys.executable, sys.executable, "--repeats", "1", "--out",
         str(tmp_path), cwd=tmp_path)
    rows = [line for line in (tmp_path / "probe.jsonl").read_text().splitlines() if line]
    assert len(rows) == 4  # A, B, B, A
    report = (tmp_path / "report.md").read_text()
    assert "initial identical on both; final identical on both" in report and "raw `mj_step` rate" in report


def test_the_probe_compares_two_checkouts_paired(tmp_path):
    repo = Path(__file__).resolve().parent.parent
    _run("mujoco_version_probe.py", "--checkouts", str(repo), str(repo), "--repeats", "1", "--out", str(tmp_path),
         cwd=tmp_path)
    rows = [json.loads(line) for line in (tmp_path / "probe.jsonl").read_text().splitlines() if line]
    assert len(rows) == 4 and len({row["package"] for row in rows}) == 1
    assert rows[0]["package"].startswith(". (")  # this repository, shown relative to itself
    assert all(row["env_episode_s"] > 0 for row in rows)
    report = (tmp_path / "report.md").read_text()
    assert "Two checkouts, paired" in report and "env return identical on both" in report


def test_a_report_shows_a_command_without_this_hosts_scratch_paths(monkeypatch):
    monkeypatch.syspath_prepend(str(BENCH))
    import provenance

    inside = str(BENCH / "reference" / "main-job")
    text = provenance.header(["benchmarks/x.py", "--out", "/tmp/scratch/run7", "--python", "/opt/venv42/bin/python",
                              "--summary", inside, "--seed", "3"], rate=1.0)
    command = next(line for line in text.splitlines() if line.startswith("- command:"))
    assert command == ("- command: `python benchmarks/x.py --out .../run7 --python .../venv42/bin/python "
                       "--summary benchmarks/reference/main-job --seed 3`")


def test_paired_designs_quick_compares_two_checkouts_design_by_design(tmp_path):
    repo = str(BENCH.parent)
    text = _run("paired_designs.py", "--checkouts", repo, repo, "--quick", "--out", str(tmp_path / "p"), cwd=tmp_path)
    table = pd.read_csv(tmp_path / "p" / "fitness.csv")
    assert len(table) == 3 and table.same_bits.all() and (table.difference == 0).all()  # one checkout: one answer
    assert "| 3 of 3 |" in text


def test_install_size_quick_measures_the_checkout_in_a_new_venv(tmp_path):
    """The quick form installs the checkout alone (--no-deps) in a new venv and reports its installed bytes."""
    _run("install_size.py", "--quick", "--out", str(tmp_path), cwd=tmp_path)
    table = pd.read_csv(tmp_path / "packages.csv")
    assert list(table.name) == ["hexapod-gym"] and (table.source == "checkout").all()
    assert table.installed_bytes.iloc[0] > 0 and table.download_bytes.isna().all()  # nothing downloaded for it
    summary = json.loads((tmp_path / "summary.json").read_text())
    assert summary[0]["packages"] == 1 and summary[0]["venv_growth_bytes"] > 0
    assert "| quick | `pip install -e . --no-deps` | 1 |" in (tmp_path / "report.md").read_text()
