"""Our problems in other optimisation tools: Optuna / OptunaHub, IOHexperimenter (``ioh``) and pymoo.

Each adapter is its own module, imported on demand (the tools are optional extras):

* :mod:`optimizers.integrations.optuna` — ``OptunaProblem``: an Optuna objective and an OptunaHub-style
  benchmark problem (``search_space``, ``directions``, ``evaluate(params)``); extra ``[optuna]``.
  (Optuna's samplers as our plugins are the registry's ``optuna:<SamplerName>``.)
* :mod:`optimizers.integrations.ioh` — ``IOHProblem``: an ``ioh`` problem whose loggers write
  IOHanalyzer data while any optimiser runs; extra ``[ioh]``.
* :mod:`optimizers.integrations.pymoo` — ``PymooProblem``: a vectorised pymoo ``Problem`` evaluated
  on our executors, for any pymoo algorithm (pymoo comes with the `ga` and `mo` extras).
"""

__all__: list[str] = []
