"""``minimize``: run an optimiser plugin on a problem within an exact budget, resumably.

Each generation: ``optimizer.ask()`` → truncate to the remaining budget → evaluate the batch on the backend
(in parallel; each evaluation is written to the store the moment it, or its batch, completes) → ``tell``
the fitnesses *in ask order* → checkpoint the optimiser's state → ``callback``.  Because records and tells
follow ask order, the same seed gives the same history bit for bit whatever the executor, the number of
workers or the order in which evaluations complete.

Resume (``store=path, resume=True``): the store must prove its integrity (every row's checksum, the
checkpoint's, the told chain: :mod:`optimizers.store`) and its metadata must match the run (problem
description, optimiser, options, seed, budget), else a ``StoreError``/``ValueError``; both are checked
while the store is open read-only, so a refused resume changes no file.  The optimiser is restored from the latest
checkpoint and asks the next generation again; the asks are checked against the evaluations already
stored for that generation (bit for bit: a mismatch means a non-deterministic plugin and raises), the
stored results are reused and only the missing points are evaluated.  So no completed evaluation is lost
or run twice, and a resumed run ends with the same history as an uninterrupted one.

Extension (``resume=True, extend=True`` with a budget larger than the stored one): a finished (or interrupted)
run continues to the larger budget.  A fresh optimiser built for the new budget replays the stored run —
each generation asked, checked against the store bit for bit and told the stored fitnesses, nothing evaluated
again — and then goes on; so the stored history is unchanged and the continuation is that of a run started
with the larger budget.  Only plugins whose asks do not depend on the budget allow it (their
``budget_dependence`` is empty: ``pso``, ``cmaes``, ``random``, ``ga``, ``optuna:*``, the multi-objective
pymoo plugins and ``mo-random``); the others (``ng:*``, ``two-step``) are refused with the reason, and so is a
run whose budget ended inside a generation (its optimiser was told a part of that generation only).

Multi-objective problems (``problem.objective_names``, see :mod:`optimizers.multiobjective`): each
evaluation's objective vector is recorded among its objectives under those names (history columns, the
store's objectives JSON); a multi-objective plugin is built with the problem's ``n_objectives`` and told
the vectors, any other plugin minimises the scalar ``fitness``.

Constrained problems (``problem.constraint_names``): each evaluation's constraint values are recorded the same
way, under those names, with a ``feasible`` column (1 when every value is ≤ 0, else 0); a plugin that reads
constraints (``optimizer.constrained``) is told them with the fitnesses, the others see the fitness alone.

Ctrl-C (``KeyboardInterrupt``) or SIGTERM (how ``timeout``, SLURM and ``kill`` stop a job; raised as
:class:`Terminated`, a ``KeyboardInterrupt``, when SIGTERM has no handler of the caller's): the store write
in progress is finished, the store is marked ``interrupted`` and closed, the worker processes are ended,
and the exception is re-raised; resume later.  A resume that fails before it evaluates anything (a store
that does not match, a damaged checkpoint, an unreachable scheduler) leaves the stored status as it was.

Workers that cannot evaluate at all stop the run with one :class:`~optimizers.executors.WorkersFailedError`
instead of a history of penalties: worker processes that die before they start, or a session whose first
evaluations — one per worker, at least two, at most the first batch — all fail (``evaluation_error`` or
``worker_failed``); those are not stored.
"""

from __future__ import annotations

import functools
import importlib.metadata
import multiprocessing
import platform
import signal
import threading
import time
import warnings
from collections.abc import Callable, Mapping
from contextlib import contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np
from tqdm.auto import tqdm

from . import registry
from .base import MAX_SEED, Optimizer, as_integer
from .executors import EVALUATION_ERROR, SPAWN_HINT, WORKER_FAILED, WorkersFailedError, make_backend
from .multiobjective import MultiObjectiveOptimizer, is_multi_objective, recorded_vector
from .problem import Problem
from .store import RunStore, StoredEvaluation, StoreError, StoreRecoveryWarning, normalise

if TYPE_CHECKING:
    import pandas as pd

__all__ = ["minimize", "resume", "Result", "GenerationInfo", "TIMING_COLUMNS", "FEASIBLE_COLUMN", "Terminated"]

#: History columns that measure time (they differ between runs; everything else is reproducible).
TIMING_COLUMNS = ("wall_time_s", "eval_time_s")
#: The history column of a constrained problem's evaluations: 1.0 when every constraint value is ≤ 0, else 0.0.
FEASIBLE_COLUMN = "feasible"

#: Metadata that must match for a store to be resumed.
_IDENTITY = ("problem", "optimizer", "options", "seed", "budget")


@dataclass(frozen=True)
class GenerationInfo:
    """What ``callback`` receives after each generation has been told; return ``True`` to stop the run."""

    generation: int
    n_evaluations: int  # evaluations recorded so far (this run and resumed sessions)
    budget: int
    fitnesses: np.ndarray  # this generation's, in ask order
    best_fitness: float
    best_x: np.ndarray
    wall_time_s: float
    optimizer: Optimizer


@dataclass
class Result:
    """The outcome of :func:`minimize`.

    ``history`` has one row per evaluation, index ``eval`` (0 … n−1, ask order), columns ``generation``,
    every parameter by name (``problem.parameters(x)``: fixed ones of a ``SubspaceProblem`` too), every
    objectives key (NaN where an evaluation failed), ``fitness``, ``flags`` (tuple of str; read it as
    ``history["flags"]``, since ``DataFrame.flags`` is a pandas attribute), ``wall_time_s`` (run time in s
    when it completed, summed over resumed sessions) and ``eval_time_s`` (s spent evaluating it: its equal
    share of its ``evaluate_batch`` call).
    ``best_eval`` is the row of the best evaluation (the first, on ties); ``options`` are all the plugin's
    options, defaults included; ``stopped_early`` is set when ``callback`` stopped the run before the budget
    was spent; ``n_generations`` counts the generations told.
    """

    best_parameters: dict[str, float]
    best_fitness: float
    best_x: np.ndarray
    best_eval: int
    history: pd.DataFrame
    n_evaluations: int
    optimizer: str
    options: dict[str, Any]
    seed: int
    budget: int
    wall_time_s: float
    store_path: Path | None = None
    stopped_early: bool = False
    n_generations: int = 0
    #: What the plugin reports about the run (its ``report()``, e.g. two-step's CR table and phases).
    extra: dict[str, Any] = field(default_factory=dict)

    def __repr__(self) -> str:
        return (f"Result(optimizer={self.optimizer!r}, best_fitness={self.best_fitness:.6g}, "
                f"n_evaluations={self.n_evaluations}/{self.budget}, wall_time_s={self.wall_time_s:.3g})")


def resolve_optimizer(optimizer) -> tuple[str, Callable[..., Optimizer]]:
    """``(name, factory)`` of ``optimizer``: a registered name (``"ng:<name>"`` too) or a factory with a ``name``."""
    if isinstance(optimizer, str):
        return optimizer, registry.factory(optimizer)
    name = getattr(optimizer, "name", None)
    if callable(optimizer) and isinstance(name, str) and name and not isinstance(optimizer, Optimizer):
        return name, optimizer
    raise ValueError(f"optimizer must be a registered name ({', '.join(registry.available())}, 'ng:<name>') or "
                     f"an optimiser factory with a name, got {optimizer!r}")


def versions(distributions) -> dict[str, str]:
    """Python's version and those of the installed ``distributions`` (the ones not installed are left out)."""
    out = {"python": platform.python_version()}
    for dist in distributions:
        try:
            out[dist] = importlib.metadata.version(dist)
        except importlib.metadata.PackageNotFoundError:
            pass
    return out


def build_optimizer(problem: Problem, optimizer, options: Mapping[str, Any] | None = None, *, seed: int = 0,
                    budget: int | None = None) -> tuple[str, Optimizer, int]:
    """``(name, optimiser, budget)``: the plugin ``optimizer`` built for ``problem`` as :func:`minimize` builds it
    (multi-objective plugins for the problem's objectives; ``budget=None``: the plugin's default budget), its
    options checked.  A caller that wants a bad option refused before it prepares a run calls this first."""
    name, make = resolve_optimizer(optimizer)
    if is_multi_objective(make):
        if problem.n_objectives < 2:
            raise ValueError(f"optimizer {name!r} is multi-objective; the problem has one objective (give it "
                             f"objective_names, e.g. hexapod_gym.app.mo_problem.HexapodMOProblem)")
        make = functools.partial(make, n_objectives=problem.n_objectives)
    options = dict(options or {})
    if budget is None:
        # the default budget is the options' (PSO: popsize × generations): read from a probe, then the optimiser
        # is built for it (a plugin may shape itself by its budget)
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            budget = make(problem.space, seed, budget=None, **options).default_budget()
        if budget is None:
            raise ValueError(f"budget is required for optimizer {name!r} (it has no default budget)")
    budget = as_integer("budget", budget, 1)
    opt = make(problem.space, seed, budget=budget, **options)
    if opt.constrained and not problem.constraint_names:
        raise ValueError(f"optimizer {name!r} reads constraints; the problem has none (give it constraint_names, "
                         f"e.g. hexapod_gym.app.problem.HexapodProblem)")
    if hasattr(opt, "bind_problem"):  # a plugin that evaluates the problem's cheaper levels itself (multi-fidelity)
        opt.bind_problem(problem)
    return name, opt, budget


class Terminated(KeyboardInterrupt):
    """SIGTERM arrived during :func:`minimize` (handled like Ctrl-C: the run can be resumed)."""


@contextmanager
def _sigterm_as_interrupt():
    """Raise :class:`Terminated` on SIGTERM while the run goes on (main thread, no handler of the caller's)."""
    if threading.current_thread() is not threading.main_thread() or signal.getsignal(signal.SIGTERM) != signal.SIG_DFL:
        yield
        return

    def terminated(signum, frame):
        raise Terminated("SIGTERM")

    signal.signal(signal.SIGTERM, terminated)
    try:
        yield
    finally:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


_FAILED_FLAGS = {WORKER_FAILED, EVALUATION_ERROR}


class _Probation:
    """Holds back the first outcomes of a session while every one of them failed; when as many have failed as
    there are workers (at least two, at most the first batch), the run stops (see the module docstring)."""

    def __init__(self, parallel: bool):
        self.parallel, self.size, self.held = parallel, None, []
        self.n_workers = 1

    def begin(self, n_workers: int, batch: int) -> None:
        if self.size is None:
            self.size, self.n_workers = min(max(2, n_workers), batch), n_workers

    def admit(self, record: StoredEvaluation) -> list[StoredEvaluation]:
        """The records to store now (``record`` and any held back): none while all have failed so far."""
        if not self.size:
            return [record]
        if _FAILED_FLAGS & set(record.flags):
            self.held.append(record)
            if len(self.held) >= self.size:
                raise self._error()
            return []
        self.size = 0  # one success: the workers work
        admitted, self.held = [*self.held, record], []
        return admitted

    def _error(self) -> WorkersFailedError:
        flags = sorted({f for r in self.held for f in r.flags if f in _FAILED_FLAGS})
        error = next((r.error for r in self.held if r.error), "") or ""
        cause = error.strip().splitlines()[-1] if error.strip() else "no error text"
        hint = f" ({SPAWN_HINT})" if self.parallel else ""
        return WorkersFailedError(
            f"every worker failed its first evaluation ({len(self.held)} of {len(self.held)} with {self.n_workers} "
            f"worker(s): {', '.join(flags)}): {cause}; nothing was stored for them{hint}")


def _open_store(path, meta: dict, resume: bool, extend: str | None = None) -> tuple[RunStore, bool, bool]:
    """The run store, whether it is resumed, and whether the resume extends its budget.  ``extend``: the
    plugin's ``budget_dependence`` when an extension is asked (``None``: not asked)."""
    path = Path(path)
    if not (resume and path.exists()):  # resume=True on a missing file starts the run (documented)
        return RunStore.create(path, meta), False, False
    extending = []

    def same_run(stored: dict) -> None:  # checked while the store is still read-only: a refusal writes nothing
        diffs = [k for k in _IDENTITY if stored.get(k) != normalise(meta[k])]
        if extend is not None and diffs == ["budget"]:
            old, new = stored.get("budget"), meta["budget"]
            problem = None
            if not (isinstance(old, int) and old < new):
                problem = f"its budget is {old!r}; an extension needs a larger budget than that, got {new}"
            elif extend:
                problem = f"optimizer {meta['optimizer']!r} cannot extend a run: {extend}"
            if problem:
                raise ValueError(f"cannot extend {path} to a budget of {new}: {problem}")
            extending.append(True)
            return
        if diffs:
            detail = "; ".join(f"{k}: stored {stored.get(k)!r}, now {normalise(meta[k])!r}"
                               for k in diffs if k != "problem")
            raise ValueError(f"cannot resume {path}: it was written for a different {', '.join(diffs)}"
                             + (f" ({detail})" if detail else " (problem.describe() differs)"))
        was, now = stored.get("versions") or {}, meta.get("versions") or {}
        changed = [f"{k} {was[k]} → {now.get(k)}" for k in was if now.get(k) != was[k]]
        if changed:  # the run's bits may depend on them (an optimiser's state is unpickled as it was stored)
            warnings.warn(f"resuming {path} with other versions than it was recorded with ({', '.join(changed)}): "
                          "the rest of the run may differ from an uninterrupted run on the recorded versions",
                          RuntimeWarning, stacklevel=4)

    store = RunStore.open(path, write=True, check=same_run)
    return store, True, bool(extending)


class _Row:
    """One evaluation in memory, compactly (about 1 kB whatever the number of objectives): values in arrays
    aligned to name tuples shared by all rows that have the same names."""

    __slots__ = ("eval", "generation", "x", "fitness", "flags", "wall_time_s", "eval_time_s",
                 "parameter_names", "parameter_values", "objective_names", "objective_values")

    def __init__(self, record: StoredEvaluation, names: dict[tuple, tuple]):
        self.eval, self.generation, self.x = record.eval, record.generation, np.asarray(record.x, float)
        self.fitness, self.flags = float(record.fitness), tuple(record.flags)
        self.wall_time_s, self.eval_time_s = record.wall_time_s, record.eval_time_s
        self.parameter_names = names.setdefault(tuple(record.parameters), tuple(record.parameters))
        self.parameter_values = np.fromiter(record.parameters.values(), float, len(record.parameters))
        self.objective_names = names.setdefault(tuple(record.objectives), tuple(record.objectives))
        self.objective_values = np.fromiter(record.objectives.values(), float, len(record.objectives))

    def objectives(self) -> dict[str, float]:
        return dict(zip(self.objective_names, self.objective_values.tolist()))


class _History:
    """The rows of a run by evaluation index, and the ``Result.history`` DataFrame built from them."""

    def __init__(self, records=()):
        self.rows: dict[int, _Row] = {}
        self._names: dict[tuple, tuple] = {}
        for record in records:
            self.add(record)

    def add(self, record: StoredEvaluation) -> _Row:
        row = self.rows[record.eval] = _Row(record, self._names)
        return row

    def best(self) -> _Row | None:
        return min(self.rows.values(), key=lambda r: (r.fitness, r.eval), default=None)

    def frame(self) -> pd.DataFrame:
        import pandas as pd

        ordered = [self.rows[i] for i in sorted(self.rows)]
        parameters: dict[str, np.ndarray] = {}
        objectives: dict[str, np.ndarray] = {}
        for j, row in enumerate(ordered):
            for columns, names, values in ((parameters, row.parameter_names, row.parameter_values),
                                           (objectives, row.objective_names, row.objective_values)):
                for name, value in zip(names, values):
                    columns.setdefault(name, np.full(len(ordered), np.nan))[j] = value
        data = {"generation": [r.generation for r in ordered], **parameters}
        data.update({k: v for k, v in objectives.items() if k not in data})
        data["fitness"] = [r.fitness for r in ordered]
        data["flags"] = [r.flags for r in ordered]
        data["wall_time_s"] = [r.wall_time_s for r in ordered]
        data["eval_time_s"] = [r.eval_time_s for r in ordered]
        return pd.DataFrame(data, index=pd.Index([r.eval for r in ordered], name="eval"))


def _check_stored(records: Mapping[int, _Row], indices: range, xs, generation: int, name: str, path,
                  replaying: bool = False) -> None:
    """The stored evaluations of the generation in flight are what the restored plugin asks again; else a
    :class:`~optimizers.store.StoreError` (one line, the run cannot be continued exactly)."""
    for i, x in zip(indices, xs):
        if i in records and not (np.array_equal(records[i].x, x) and records[i].generation == generation):
            raise StoreError(path, f"cannot resume {path}: evaluation {i} in the store is not what {name} asks now "
                                   f"(is the plugin deterministic given its seed?)")
    if not replaying and any(i >= indices.stop for i in records):
        raise StoreError(path, f"cannot resume {path}: the store holds evaluations beyond the generation in flight")


def _check_objectives(index: int, objectives: Mapping) -> None:
    """Every objective a number (the history's columns); a string or a dict is refused, naming the evaluation."""
    for key, value in objectives.items():
        if not isinstance(key, str) or not isinstance(value, (int, float, np.integer, np.floating)):
            raise ValueError(f"the problem's evaluation {index} returned objective {key!r} = {value!r:.60} "
                             f"({type(value).__name__}); Evaluation.objectives maps names to numbers")


def minimize(problem: Problem, budget: int | None = None, *, optimizer="pso", options: Mapping[str, Any] | None = None,
             executor=None, n_workers: int = 1, callback: Callable[[GenerationInfo], bool | None] | None = None,
             seed: int = 0, store: str | Path | None = None, resume: bool = False, extend: bool = False,
             progress: bool = True) -> Result:
    """Minimise ``problem.evaluate(x).fitness`` with the optimiser plugin ``optimizer``.

    Parameters
    ----------
    problem:
        The :class:`~optimizers.problem.Problem` (deterministic; picklable for parallel executors).
    budget:
        Exactly this many evaluations (the last generation is truncated to fit).  ``None``: the plugin's
        default (PSO with ``generations``: ``popsize × generations``), else a ``ValueError``.
    optimizer, options:
        A registered name (``optimizers.available()``, ``"ng:<name>"``) or a factory, and its options.
    executor, n_workers:
        Where evaluations run (see :mod:`optimizers.executors`): ``None``/``"serial"``/``"processes"``/
        ``"dask-local"``/``"dask://HOST:PORT"``/an executor/a ``distributed.Client``, or ``"batched"``: this
        process, each generation one ``problem.evaluate_batch`` on ``n_workers`` threads.  Every backend
        hands the problem whole batches (a generation, or each worker's share of it).
    callback:
        Called with a :class:`GenerationInfo` after each generation; returning ``True`` stops the run
        (``Result.stopped_early``; a resume continues it).
    seed:
        Seed of the optimiser, an integer in [0, 2**32 − 1]; the same seed gives the same history.
        ``seed``, ``budget`` and ``n_workers`` follow one rule (:func:`~optimizers.base.as_integer`): an
        ``int`` or a NumPy integer, never a bool, a float or a string.
    store, resume:
        Path of the SQLite run store (see :mod:`optimizers.store`; its directory must exist);
        ``resume=True`` continues the run stored there, or starts it if the file does not exist yet (so
        the same call starts and continues a run).  Without ``resume`` the file must not exist.
    extend:
        With ``resume``: a ``budget`` larger than the stored run's extends it (module docstring, *Extension*);
        without ``extend`` a different budget is refused.
    progress:
        Show a tqdm bar (evaluations done / budget, best fitness, and the time left at the run's average rate
        so far, so that generations completing a batch at a time give an honest estimate).

    The optimiser is built once (:func:`build_optimizer`); the run ends at the budget, when ``callback``
    returns ``True``, or when the optimiser's :meth:`~optimizers.base.Optimizer.stop` says it has nothing more
    to ask; ``Result.extra`` is its :meth:`~optimizers.base.Optimizer.report`.
    """
    if getattr(multiprocessing.current_process(), "_inheriting", False):
        # a spawned worker importing the main script, which calls minimize at its top level: stop at once
        # (the same test as multiprocessing's own "bootstrapping phase" error), before any work
        raise WorkersFailedError(f"minimize was called while a worker process imported the main script: {SPAWN_HINT}")
    if options is not None and not isinstance(options, Mapping):
        raise TypeError(f"options must be a mapping of the plugin's option names to values, got "
                        f"{type(options).__name__}")
    twice = [k for k in ("seed", "budget") if k in (options or {})]
    if twice:
        raise ValueError(f"{', '.join(twice)} given in options: they are minimize's own arguments "
                         f"({', '.join(f'{k}=' for k in twice)}), set once")
    if not isinstance(progress, (bool, np.bool_)):
        raise ValueError(f"progress must be True or False, got {type(progress).__name__} {progress!r}")
    seed = as_integer("seed", seed, 0, MAX_SEED)
    as_integer("n_workers", n_workers, 1)
    if budget is not None:
        budget = as_integer("budget", budget, 1)
    name, opt, budget = build_optimizer(problem, optimizer, options, seed=seed, budget=budget)
    meta = {"problem": problem.describe(), "optimizer": name, "options": opt.config, "seed": int(seed),
            "budget": budget, "versions": versions((*_OWN_DISTRIBUTION, "numpy", *opt.libraries)),
            "created_at": time.time(), "status": "running"}
    if not isinstance(extend, bool):
        raise ValueError(f"extend must be True or False, got {extend!r}")
    if extend and not (resume and store is not None):
        raise ValueError("extend=True extends a stored run: give store= and resume=True")
    dependence = getattr(opt, "budget_dependence", "it has no budget_dependence attribute") if extend else None
    run_store, resumed, extending = (_open_store(store, meta, resume, dependence) if store is not None
                                     else (None, False, False))
    run = _Run(problem, opt, name, budget, run_store, resumed, extending, store)
    try:
        run.restore()
        parallel = executor not in ("serial", None) or n_workers != 1
        with _sigterm_as_interrupt(), make_backend(executor, n_workers, problem) as backend, \
                run.progress_bar(progress):
            while run.n_told < budget and not run.stopped:
                run.generation_on(backend, parallel, callback)
        run.status = "complete" if run.n_told >= budget else "stopped"
    except KeyboardInterrupt:  # Ctrl-C, or SIGTERM (Terminated)
        if run.status is not None:
            run.status = "interrupted"
        raise
    finally:
        run.close_store()
    return run.result(store)


#: The distribution this package ships in (its version is recorded with a run), if installed.
_OWN_DISTRIBUTION = tuple(importlib.metadata.packages_distributions().get(__name__.partition(".")[0], ()))[:1]


class _Run:
    """One session of :func:`minimize`: the history, the optimiser, the store, the progress bar and the counters;
    each generation is ask → evaluate the missing points → store each outcome → tell → checkpoint → callback."""

    def __init__(self, problem: Problem, opt: Optimizer, name: str, budget: int, store: RunStore | None,
                 resumed: bool, extending: bool = False, store_path=None):
        self.problem, self.opt, self.name, self.budget, self.store = problem, opt, name, budget, store
        # an extension (module docstring): the stored run is replayed with the fresh optimiser, then continued
        self.extending, self.store_path, self.told_end, self.replay_end = extending, store_path, 0, 0
        self.vector_names = tuple(problem.objective_names)
        self.constraint_names = tuple(problem.constraint_names)
        self.multi = isinstance(opt, MultiObjectiveOptimizer)
        self.history = _History()
        self.generation, self.n_told, self.offset_s = 0, 0, 0.0
        self.resumed, self.verify, self.stopped = resumed, resumed, False
        # What the store's status becomes at the end; None: leave it (a resume that fails before it evaluates)
        self.status = None if resumed else "failed"
        self.best: _Row | None = None
        self.bar = None
        self.probation: _Probation | None = None
        self.start = time.perf_counter()

    def restore(self) -> None:
        """A resumed run: its evaluations, its time so far and the optimiser's latest checkpoint (an extension
        replays the whole run with the fresh optimiser instead)."""
        if self.resumed:
            self.history = _History(self.store.evaluations().values())
            self.offset_s = self.store.elapsed_s()
            checkpoint = self.store.latest_checkpoint()
            if self.extending:
                self.told_end, checkpoint = (checkpoint.n_told if checkpoint is not None else 0), None
            if checkpoint is not None:
                self.opt.load_state_dict(checkpoint.state)
                self.generation, self.n_told = checkpoint.generation + 1, checkpoint.n_told
        self.start = time.perf_counter()
        self.best = self.history.best()
        records = self.history.rows
        # an extension: generations wholly in the store are replayed (asked, checked, told), not evaluated
        self.replay_end = max(records) + 1 if self.extending and records else 0

    def elapsed_s(self) -> float:
        return self.offset_s + time.perf_counter() - self.start

    def progress_bar(self, progress: bool):
        """The tqdm bar over the budget.  Its rate is the average since the session started (``smoothing=0``):
        a generation evaluated as one batch completes many evaluations at once, which a moving average of the
        intervals between updates would read as either one evaluation's time or no time at all."""
        self.bar = tqdm(total=self.budget, initial=len(self.history.rows), unit="eval", desc=self.name,
                        disable=not progress, smoothing=0)
        if self.best is not None:
            self.bar.set_postfix(best=f"{self.best.fitness:.6g}")
        return self.bar

    def generation_on(self, backend, parallel: bool, callback) -> None:
        """Ask, evaluate what the store does not hold yet, tell, checkpoint and call back, for one generation."""
        opt, records = self.opt, self.history.rows
        xs = opt.ask()[: self.budget - self.n_told]
        indices = range(self.n_told, self.n_told + len(xs))
        replaying = indices.stop < self.replay_end
        if self.verify:  # the first generation after a resume: reuse what the store already has
            _check_stored(records, indices, xs, self.generation, self.name, self.store_path, replaying)
            self.verify = replaying
        missing = [(i, x) for i, x in zip(indices, xs) if i not in records]
        if self.extending and missing and len(missing) < len(xs) and indices.start < self.told_end:
            raise ValueError(f"cannot extend {self.store_path}: its budget ended inside generation {self.generation} "
                             f"({len(xs) - len(missing)} of its {len(xs)} points), so its optimiser was told "
                             f"a part of that generation only; a run can be extended when its budget ends "
                             f"at a generation boundary")
        if missing:
            if self.probation is None:
                self.probation = _Probation(parallel)
            self.probation.begin(backend.n_workers, len(missing))
        if missing and self.status is None:  # a resume that gets this far is running again
            if self.extending:
                self.store.set_meta("budget", self.budget)
            self.store.set_meta("status", "running")
            self.status = "failed"
        for outcome in backend.run_batches(missing):
            self._record(outcome)
        fitnesses = np.array([records[i].fitness for i in indices])
        told = {}
        if opt.constrained:  # a failed evaluation, with none recorded, is told PENALTY_FITNESS on each
            told["constraints"] = [recorded_vector(records[i].objectives(), self.constraint_names) for i in indices]
        if self.multi:
            opt.tell(xs, fitnesses, [recorded_vector(records[i].objectives(), self.vector_names) for i in indices],
                     **told)
        else:
            opt.tell(xs, fitnesses, **told)
        self.n_told += len(xs)
        if self.store is not None and not (self.extending and not missing):  # a replayed generation has its
            self.store.write_checkpoint(self.generation, self.n_told, opt.state_dict())  # checkpoint already
        if callback is not None:
            best = self.best
            info = GenerationInfo(self.generation, self.n_told, self.budget, fitnesses, best.fitness, best.x.copy(),
                                  self.elapsed_s(), opt)
            self.stopped = bool(callback(info))
        self.stopped = self.stopped or bool(opt.stop())
        self.generation += 1

    def _record(self, outcome) -> None:
        """Store one outcome (once the probation admits it) and count it in the history and the bar."""
        ev = outcome.evaluation
        objectives = dict(ev.objectives)
        _check_objectives(outcome.index, objectives)  # before it is stored: the store stays resumable
        if self.vector_names and ev.values:  # the objective vector, by name (so the store keeps it)
            if len(ev.values) != len(self.vector_names):
                raise ValueError(f"the problem returned {len(ev.values)} objective values for "
                                 f"{len(self.vector_names)} objective_names")
            objectives.update(zip(self.vector_names, ev.values))
        if self.constraint_names and ev.constraints:  # the constraint values by name, and whether all hold
            if len(ev.constraints) != len(self.constraint_names):
                raise ValueError(f"the problem returned {len(ev.constraints)} constraint values for "
                                 f"{len(self.constraint_names)} constraint_names")
            objectives.update(zip(self.constraint_names, ev.constraints))
            objectives[FEASIBLE_COLUMN] = float(ev.feasible)
        new_record = StoredEvaluation(outcome.index, self.generation, outcome.x, self.problem.parameters(outcome.x),
                                      objectives, ev.fitness, ev.flags, outcome.error, outcome.attempts,
                                      outcome.eval_time_s, self.elapsed_s(), time.time())
        for record in self.probation.admit(new_record):
            if self.store is not None:
                self.store.write_evaluation(record)
            row = self.history.add(record)
            best = self.best
            if best is None or (row.fitness, row.eval) < (best.fitness, best.eval):
                self.best = row
                self.bar.set_postfix(best=f"{row.fitness:.6g}", refresh=False)
            self.bar.update(1)

    def close_store(self) -> None:
        if self.store is not None:
            try:
                if self.status is not None:
                    self.store.set_meta("status", self.status)
            finally:
                self.store.close()

    def result(self, store) -> Result:
        best, opt = self.best, self.opt
        return Result(best_parameters=self.problem.parameters(best.x), best_fitness=best.fitness,
                      best_x=best.x.copy(), best_eval=best.eval, history=self.history.frame(),
                      n_evaluations=len(self.history.rows), optimizer=self.name, options=dict(opt.config),
                      seed=int(opt.seed), budget=self.budget, wall_time_s=self.elapsed_s(),
                      store_path=None if store is None else Path(store), stopped_early=self.status == "stopped",
                      n_generations=self.generation, extra=opt.report())


def resume(path: str | Path, problem: Problem, *, optimizer=None, **kwargs) -> Result:
    """Continue the run stored at ``path`` with its own optimiser, options, seed and budget.

    ``optimizer`` is needed only when the run used a factory that is not registered under its name;
    ``kwargs`` go to :func:`minimize` (``executor``, ``n_workers``, ``callback``, ``progress``).
    """
    with warnings.catch_warnings():  # what a crash lost is reported (and recorded) once, by minimize's open
        warnings.simplefilter("ignore", StoreRecoveryWarning)
        with RunStore.open(path) as store:  # read-only: a resume that is refused writes nothing
            meta = store.meta
    return minimize(problem, meta["budget"], optimizer=optimizer or meta["optimizer"], options=meta["options"],
                    seed=meta["seed"], store=path, resume=True, **kwargs)
