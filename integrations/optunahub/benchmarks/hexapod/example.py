from __future__ import annotations

import optuna
import optunahub

hexapod = optunahub.load_module("benchmarks/hexapod")
problem = hexapod.Problem("pair-flat", measured_cycles=1, constraints=True)
study = optuna.create_study(directions=problem.directions, sampler=optuna.samplers.TPESampler(seed=0))
study.optimize(problem, n_trials=10)
print(study.best_trial.params, study.best_trial.value)
