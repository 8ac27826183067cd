"""Many simulations stepped together: one MuJoCo call per control period for a whole batch of bodies.

Every morphology compiles to a model of the same sizes (the topology is fixed), so the members of
a batch — any morphologies, on any scenarios — are stepped by one call of MuJoCo's own batching,
``mujoco.batch.Batch.rollout``, per control period: the period's physics steps of every live member, in C,
with the GIL released (``advance``: on a pool of ``threads`` threads; ``run``: ``threads`` shares of the
members, each one such call per period from its own Python thread).  Between the calls the bookkeeping of
:class:`~hexapod_gym.simulation.Simulation` (set-point ramps, battery voltage, warning, clock, finiteness and
fall checks) is done for all the batched members at once, numpy calls over the members that compute each
member's numbers with the single simulation's operations in its order; each member's record and ``MjData``
are its own, so a member's trace is **bit for bit** the trace ``simulate`` gives it alone
(``tests/test_batch.py``).  A member that falls or diverges leaves the batch; the others go on unchanged.

Why ``mujoco.batch`` rather than ``mujoco.rollout``: ``rollout`` steps the members on one ``MjData`` per
*thread*, so a member's solver warm start (``qacc_warmstart``) at the end of a period is overwritten by the
next member's; the one-at-a-time path carries it into the next period (``Simulation._physics``), and the
constraint solver's result depends on it in the last bits.  ``mujoco.batch`` keeps each member's
``mjSTATE_INTEGRATION`` row (state, controls *and* warm start) and steps it with the same ``mj_step``.

Memory: a batch's models, data and records are freed when it ends, but glibc's ``malloc`` keeps freed memory
in the arena of the thread that freed it, and the threads of a batched optimisation free into several arenas
that the next generation does not reuse, so a long batched run's resident memory grows.
:meth:`BatchSimulation.run` therefore ends with :func:`release_freed_memory` (glibc's ``malloc_trim(0)``), which
changes no result (the measurements before and after: ``benchmarks/reference/main_job_memory/``).
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from . import electromechanics as em
from ._validate import integer
from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .failures import WARNING_INDEX, BatchFailureRules
from .simulation import Simulation, hold_ramp
from .trace import Trace

__all__ = ["BatchSimulation", "simulate_batch", "release_freed_memory", "contiguous_bounds"]


def _malloc_trim():
    """glibc's ``malloc_trim``, or ``None`` where the C library has none (macOS, musl, Windows)."""
    try:  # the symbols the process already has (the C library's among them): no library search
        return getattr(ctypes.CDLL(None), "malloc_trim", None)
    except (OSError, TypeError):  # Windows takes no None
        return None


_MALLOC_TRIM = _malloc_trim()


def release_freed_memory() -> bool:
    """Give the C heap's freed pages back to the operating system (``malloc_trim(0)``: every arena, not only
    the top of the main heap); whether the C library could.  Only what is already free is released: nothing
    that is in use changes, so no result does."""
    if _MALLOC_TRIM is None:
        return False
    _MALLOC_TRIM(0)
    return True

_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)


class BatchSimulation:
    """``Simulation``s stepped together, one ``mujoco.batch`` call per control period on ``threads`` threads.

    ``simulations``: members built as usual (``Simulation(morphology, scenario, …)``), all with models of
    the same sizes (any morphology and scenario of this package).  Each member stays a full
    ``Simulation``: its ``data`` holds its state after every period (the batch loads it before the call and
    writes it back after), its ``trace()`` is its record.  Members whose physics must run from Python (with
    ``use_rollout`` off, or with applied forces set in their ``data``) are stepped alone, as ``advance``
    does; everything else about them is unchanged.
    """

    def __init__(self, simulations: Sequence[Simulation], *, threads: int = 1):
        sims = tuple(simulations)
        if not sims:
            raise ValueError("simulations must hold at least one Simulation")
        if not isinstance(sims[0], Simulation):
            raise ValueError(f"simulations[0] is a {type(sims[0]).__name__}, not a Simulation")
        threads = integer("threads", threads, 1)
        first = sims[0].model
        self._signature = self._sizes(sims[0])
        for i, s in enumerate(sims):
            self._check_member(i, s)
        self.members = list(sims)
        self.threads = int(threads)
        self._batch: mj_batch.Batch | None = None  # made at the first advance (run may not need it)
        ns, n = sims[0].substeps, len(sims)
        self._ns = ns
        self._control = np.zeros((n, ns, first.nu))
        self._sensordata = np.zeros((n, ns, first.nsensordata))
        self._layout()

    def _engine(self) -> mj_batch.Batch:
        if self._batch is None:
            self._batch = mj_batch.Batch(self.members[0].model, len(self.members), nthread=self.threads)
            self._batch.set_models([s.model for s in self.members])
            self._warning_number = self._batch.warning[:, :, 1]  # (members, warnings): the counters' "number"
        return self._batch

    @staticmethod
    def _sizes(sim: Simulation) -> tuple:
        m = sim.model
        return mujoco.mj_stateSize(m, _INTEGRATION), m.nu, m.nsensordata, sim.substeps

    def _check_member(self, i: int, sim: Simulation) -> None:
        if not isinstance(sim, Simulation):
            raise ValueError(f"simulations[{i}] is a {type(sim).__name__}, not a Simulation")
        if self._sizes(sim) != self._signature:
            raise ValueError(f"simulations[{i}] has a model of other sizes than simulations[0]; a batch needs "
                             "one topology (the same robot model family and timing)")

    def set_member(self, i: int, sim: Simulation) -> None:
        """Put ``sim`` in member ``i``'s place (a simulation rebuilt for another morphology, say)."""
        if not (isinstance(i, int) and 0 <= i < len(self.members)):
            raise ValueError(f"member index must be an integer in [0, {len(self.members) - 1}], got {i!r}")
        self._check_member(i, sim)
        self.members[i] = sim
        self._layout()
        if self._batch is not None:
            self._batch.set_models([s.model for s in self.members])

    @property
    def done(self) -> bool:
        return all(s.done for s in self.members)

    @property
    def live(self) -> list[int]:
        """The members still running (not done), by index."""
        return [i for i, s in enumerate(self.members) if not s.done]

    def reset(self) -> None:
        for s in self.members:
            s.reset()

    def _layout(self) -> None:
        """The batch's per-member constants as arrays (one row per member), for its vectorised bookkeeping."""
        sims, m = self.members, self.members[0].model
        n = len(sims)

        def offset(bit) -> int:  # where a component starts in an mjSTATE_INTEGRATION row
            return mujoco.mj_stateSize(m, _INTEGRATION & (int(bit) - 1))

        self._q0, self._nqv = offset(mujoco.mjtState.mjSTATE_QPOS), m.nq + m.nv
        a0 = offset(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        a1 = offset(mujoco.mjtState.mjSTATE_XFRC_APPLIED) + mujoco.mj_stateSize(
            m, int(mujoco.mjtState.mjSTATE_XFRC_APPLIED))
        self._applied = slice(a0, a1)  # qfrc_applied and xfrc_applied, adjacent in the row
        self._w = sims[0].hold_weights  # (substeps, 1): the same for every member (same substeps)
        # the battery and drivers (each member's Supply, as arrays over the members)
        self._kt = np.array([s.supply.kt for s in sims])
        self._u_open = np.array([s.supply.u_open for s in sims])
        self._r_int = np.array([s.supply.r_int for s in sims])
        self._linear = all(s.driver == "linear" for s in sims)
        self._rules = BatchFailureRules([s.rules for s in sims])
        self._nq = m.nq
        r = sims[0].robot
        self._force_cols = slice(r.sensor_actuator_force, r.sensor_actuator_force + m.nu)
        # each member's battery current after each step and last set-point live in rows of these; the
        # member's own attributes are views of its row (rebound each period: a reset gives it new arrays)
        self._step_current = np.zeros((n, self._ns))
        self._i_buf = np.zeros((n, self._ns))  # work buffers of the battery update
        self._abs_torque = np.zeros((n, self._ns, m.nu))
        self._last = np.zeros((n, m.nu))
        self._step_current_rows = list(self._step_current)
        self._last_rows = list(self._last)

    def advance(self, ctrls: Sequence[np.ndarray | None] | None = None,
                joint_targets: Sequence[np.ndarray | None] | None = None, *,
                members: Sequence[int] | None = None) -> list[int]:
        """Run one control period of every live member; returns the indices of the members that ran.

        ``ctrls[i]``, ``joint_targets[i]``: member ``i``'s arguments of :meth:`Simulation.advance` (default,
        or ``None`` entries: its built-in gait's).  ``members``: only these (default: all); members that
        are done are skipped.

        The bookkeeping of :meth:`Simulation.advance` (set-point ramps, battery voltage, fall and divergence
        checks) is done for all the batched members at once, with numpy calls on arrays over the members
        that compute each member's numbers with the same operations in the same order (elementwise, or
        reductions along the same contiguous axis): the same bits.  Per member there remain the copies
        into its own record and the loading and saving of its ``MjData``.
        """
        sims, n = self.members, len(self.members)
        for name, seq in (("ctrls", ctrls), ("joint_targets", joint_targets)):
            if seq is not None and len(seq) != n:
                raise ValueError(f"{name} must have one entry per member ({n}), got {len(seq)}")
        live = [i for i in (range(n) if members is None else members) if not sims[i].done]
        engine = self._engine()
        state, get_state = engine.state, mujoco.mj_getState
        batched = []
        for i in live:
            s = sims[i]
            if not s.use_rollout:
                s.advance(None if ctrls is None else ctrls[i], None if joint_targets is None else joint_targets[i])
                continue
            get_state(s.model, s.data, state[i], _INTEGRATION)
            batched.append(i)
        if not batched:
            return live
        ids = np.array(batched, dtype=np.intp)
        # every member at once (the common case): basic slices, views, instead of gathers by ids
        sel = slice(None) if len(batched) == n else ids
        pushed = np.flatnonzero(state[sel, self._applied].any(axis=1))
        if len(pushed):  # applied forces: these members' physics from Python, alone (as Simulation does)
            for i in ids[pushed].tolist():
                sims[i].advance(None if ctrls is None else ctrls[i],
                                None if joint_targets is None else joint_targets[i])
            ids = np.delete(ids, pushed)
            batched = ids.tolist()
            sel = ids
            if not batched:
                return live
        j = len(batched)
        ks = np.array([sims[i].periods_run for i in batched], dtype=np.intp)
        # each member's period begins as it does alone (Simulation.start_period); the set-points
        # start + w·(target − start) of all the members are then computed at once
        start, target = np.empty((j, self._control.shape[2])), np.empty((j, self._control.shape[2]))
        for row, i in enumerate(batched):
            start[row], target[row], _ = sims[i].start_period(None if ctrls is None else ctrls[i],
                                                              None if joint_targets is None else joint_targets[i])
        control = self._control[:j]
        hold_ramp(start, target, self._w, out=control)
        self._last[sel] = control[:, -1]
        self._warning_number[sel] = 0  # each period's warnings, as rollout counts them
        failed: dict[int, str] = {}
        fine = self._sensordata[:j]
        try:
            engine.rollout(self._ns, control, record=("sensordata",), ids=ids if sel is ids else None,
                           out={"sensordata": fine})
        except mj_batch.SimulationError as exc:  # those members kept their state; the others ran to the end
            failed = {int(i): engine.error(int(i)) for i in exc.ids}
        # the battery: U₀ − R·(mean battery current of the period), clamped to [0, U₀] (Simulation._end_period)
        if self._linear:
            i_fine = em.linear_step_current(fine[:, :, self._force_cols], self._kt[sel, None], out=self._i_buf[:j],
                                            work=self._abs_torque[:j])
        else:  # the PWM driver's current, per member from its record (its Supply)
            i_fine = np.zeros((j, self._ns))
            for row, i in enumerate(batched):
                if i not in failed:
                    rec, k = sims[i].record, sims[i].periods_run
                    rec.step_sensors[k] = fine[row]
                    sims[i].supply.step_current(rec.force[k], rec.velocity[k], out=i_fine[row])
        i_mean = em.period_mean_current(i_fine)
        vmax = em.drive_voltage_limit(i_mean, self._u_open[sel], self._r_int[sel])
        self._step_current[sel] = i_fine
        # the failure rules (Simulation._check), for all members at once
        q0, nq = self._q0, self._nq
        rows = state[sel, :q0 + nq + 6]  # time, qpos and the first 6 of qvel
        flagged = self._rules.flagged(sel, ks + 1, rows[:, 0], rows[:, q0:q0 + nq], rows[:, q0 + nq:],
                                      fine[:, -1], self._warning_number[sel])
        qv = slice(q0, q0 + self._nqv)
        i_means, vmaxes = i_mean.tolist(), vmax.tolist()
        set_state, i_rows, last_rows = mujoco.mj_setState, self._step_current_rows, self._last_rows
        for row, i in enumerate(batched):
            s = sims[i]
            if i in failed:
                s.fail_period(failed[i], i_rows[i], last_rows[i])
                continue
            k = s.periods_run
            s.record.step_sensors[k] = fine[row]
            s.record.state[k] = state[i, qv]
            set_state(s.model, s.data, state[i], _INTEGRATION)
            # rare: a flagged member's own check, with the period's warning counts, for its messages
            s.finish_period(i_rows[i], i_means[row], vmaxes[row], last_rows[i], check=bool(flagged[row]),
                            warnings=self._warning_number[i, WARNING_INDEX].tolist() if flagged[row] else None)
        return live

    def _step_to_end(self) -> None:
        while not self.done:
            self.advance()

    def run(self) -> list[Trace]:
        """Run every member to the end of its protocol (or to its fall/divergence); their traces, in order.

        With ``threads`` > 1 the members are split into ``threads`` contiguous shares, each a batch of its
        own stepped by its own Python thread (MuJoCo releases the GIL while it steps): the shares need not
        wait for each other at every control period, and one share's bookkeeping overlaps the others'
        physics (a thread pool stepping one batch would meet at every 10 ms period).
        """
        n = len(self.members)
        if self.threads == 1 or n == 1:
            self._step_to_end()
        else:
            from concurrent.futures import ThreadPoolExecutor

            bounds = contiguous_bounds(n, min(self.threads, n))
            shares = [BatchSimulation(self.members[a:b], threads=1) for a, b in zip(bounds[:-1], bounds[1:])]
            with ThreadPoolExecutor(len(shares), thread_name_prefix="hexapod-batch") as pool:
                for future in [pool.submit(share._step_to_end) for share in shares]:
                    future.result()
        traces = [s.trace() for s in self.members]
        release_freed_memory()  # the batch's MuJoCo data, freed as it went, back to the OS (module docstring)
        return traces


def contiguous_bounds(n: int, k: int) -> list[int]:
    """Bounds of ``k`` contiguous shares of ``n`` items in order, of sizes differing by at most one (share ``i``
    is ``items[bounds[i]:bounds[i + 1]]``; ``k`` ≤ ``n`` leaves no share empty).  The optimiser layer's executors
    split a generation by the same sizes (``optimizers.executors``; a test ties the two)."""
    return [n * t // k for t in range(k + 1)]


def simulate_batch(cases: Sequence[tuple], *, threads: int = 1, constants: PhysicalConstants = DEFAULT_CONSTANTS,
                   cycle_period_s: float | None = None, measured_cycles: int | None = None, driver: str = "linear",
                   stop_on_fall: bool = True) -> list[Trace]:
    """``simulate`` for many ``(morphology, scenario)`` pairs at once (one batch); their traces, in order.

    Each trace equals ``simulate(morphology, scenario, …)`` with the same keyword arguments, bit for bit.
    """
    cases = list(cases)
    for i, case in enumerate(cases):
        if not (isinstance(case, tuple) and len(case) == 2):
            raise TypeError(f"cases[{i}] must be a (morphology, scenario) pair, got {type(case).__name__} {case!r:.60}")
    sims = [Simulation(m, sc, constants=constants, cycle_period_s=cycle_period_s, measured_cycles=measured_cycles,
                       driver=driver, stop_on_fall=stop_on_fall) for m, sc in cases]
    return BatchSimulation(sims, threads=threads).run()
