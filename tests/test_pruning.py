"""Staged evaluation and Optuna's pruning: the running fitness after each measured cycle, the last stage the
evaluation itself, a pruned trial stopped with its cost recorded."""

from __future__ import annotations

import pytest

optuna = pytest.importorskip("optuna")

from hexapod_gym.app.problem import HexapodProblem  # noqa: E402
from hexapod_gym.fitness import EvaluationSettings  # noqa: E402
from optimizers import QuadraticProblem  # noqa: E402
from optimizers.integrations.optuna import OptunaProblem  # noqa: E402

optuna.logging.set_verbosity(optuna.logging.WARNING)


def _run(stages):
    seen = []
    while True:
        try:
            seen.append(next(stages))
        except StopIteration as end:
            return seen, end.value


@pytest.fixture(scope="module")
def problem():
    return HexapodProblem(["flat"], EvaluationSettings(measured_cycles=2))


def test_stages_are_the_measured_cycles_and_the_last_is_the_evaluation_bit_for_bit(problem):
    x = problem.space.x0 + 0.3 * (problem.space.upper - problem.space.x0)
    seen, evaluation = _run(problem.evaluate_stages(x))
    reference = problem.evaluate(x)
    assert [stage for stage, _, _ in seen] == [1, 2]
    assert seen[0][2] < seen[1][2] == reference.objectives["physics_steps"]
    assert seen[-1][1] == evaluation.fitness == reference.fitness
    assert (evaluation.objectives, evaluation.flags, evaluation.constraints) == (
        reference.objectives, reference.flags, reference.constraints)


def test_a_problem_without_stages_is_evaluated_whole():
    q = QuadraticProblem(3)
    seen, evaluation = _run(q.evaluate_stages(q.space.x0))
    assert seen == [] and evaluation == q.evaluate(q.space.x0)


def test_a_pruned_trial_stops_after_its_first_cycle_and_records_its_cost(problem):
    # ThresholdPruner(upper=0): every running fitness (> 0) is above the threshold, so the pruner stops the trial
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1),
                                pruner=optuna.pruners.ThresholdPruner(upper=0.0))
    study.optimize(OptunaProblem(problem, pruning=True), n_trials=1)
    trial = study.trials[0]
    assert trial.state == optuna.trial.TrialState.PRUNED
    assert trial.user_attrs["pruned_at"] == 1 and list(trial.intermediate_values) == [1]
    full = problem.evaluate(problem.space.vector(trial.params)).objectives["physics_steps"]
    assert 0 < trial.user_attrs["cost"] < full


def test_an_unpruned_trial_has_the_evaluation_s_value(problem):
    study = optuna.create_study(sampler=optuna.samplers.RandomSampler(seed=1), pruner=optuna.pruners.NopPruner())
    study.optimize(OptunaProblem(problem, pruning=True), n_trials=1)
    trial = study.trials[0]
    assert trial.state == optuna.trial.TrialState.COMPLETE and sorted(trial.intermediate_values) == [1, 2]
    assert trial.value == problem.evaluate(problem.space.vector(trial.params)).fitness


def test_pruning_needs_one_objective_and_a_bool(problem):
    with pytest.raises(ValueError, match="pruning=True needs one objective"):
        OptunaProblem(problem, objectives=("flat.energy", "flat.rotation"), pruning=True)
    with pytest.raises(ValueError, match="pruning must be True or False, got 1"):
        OptunaProblem(problem, pruning=1)
