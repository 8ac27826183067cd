"""The stepping core: the control periods of N simulations as one struct of arrays.

A control period of a :class:`~hexapod_gym.simulation.Simulation` is: its set-points ramped from the period's
start to its target (first-order hold), its physics steps, and its bookkeeping — the battery current after
each step, the period's mean current and the next period's drive voltage limit, MuJoCo's warning counts, the
record row and the fall and divergence rules.  :class:`PeriodStepper` does all of that for N simulations at
once: the per-period state is arrays with one row per simulation, the arithmetic numpy calls over the rows
(each row's numbers computed with the same operations in the same order as for one row alone: the same bits),
and the physics of every row one call of MuJoCo's own batching, ``mujoco.batch.Batch.rollout`` (C, the GIL
released).  A ``Simulation`` steps through a stepper of one row; a
:class:`~hexapod_gym.batch.BatchSimulation` is a stepper over many.

The physics of a period: the steps of every row in one call of MuJoCo's C loop, each row on its own ``MjData`` in
the batch (``persistent=True``), which is then copied into the simulation's ``data`` (``Batch.get_data``, a few µs):
after a period each simulation's ``data`` is what ``mj_step`` leaves — its end state, and the positions, contacts,
forces and sensors of its last step — whether it was stepped alone or in a batch.  A simulation with
``use_rollout`` off or with applied forces set in its ``data`` (``qfrc_applied``/``xfrc_applied``, which a rollout
clears) has its steps of the period from Python, on its own ``data``.  The paths give the same bits and end a run the
same way at a MuJoCo warning or error.

Why ``mujoco.batch`` rather than ``mujoco.rollout``: ``rollout`` steps its simulations on one ``MjData`` per
*thread*, so a row's solver warm start (``qacc_warmstart``) at the end of a period would be overwritten by the
next row's; the constraint solver's result depends on it in the last bits.  ``mujoco.batch`` keeps each row's
``mjSTATE_INTEGRATION`` (state, controls *and* warm start) and steps it with the same ``mj_step``.

A stepper holds no simulation: each call is given the list of simulations whose rows it steps (their own
``MjData`` and record are theirs), so a simulation and its stepper of one row make no reference cycle.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from . import electromechanics as em
from ._validate import integer
from .failures import WARNING_INDEX

__all__ = ["PeriodStepper", "hold_ramp"]

_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)


def hold_ramp(start: np.ndarray, target: np.ndarray, weights: np.ndarray, out: np.ndarray | None = None) -> np.ndarray:
    """The first-order hold: a period's set-points after each physics step, ``start + w_j·(target − start)``.

    ``start``, ``target``: (…, nu), one period's or many (a stepper's rows, a plan's periods); ``weights``: the
    hold's weights (substeps, 1) (``Simulation.hold_weights``); the result (…, substeps, nu), into ``out`` if given.
    The one formula of the set-point ramps (a simulation's plan and every stepped period: the same bits).
    """
    out = np.multiply(weights, np.subtract(target, start)[..., None, :], out=out)
    return np.add(np.asarray(start)[..., None, :], out, out=out)


def sizes(sim) -> tuple:
    """What the rows of one stepper must share: the state size, controls, sensors and substeps of the model."""
    m = sim.model
    return mujoco.mj_stateSize(m, _INTEGRATION), m.nu, m.nsensordata, sim.substeps


class PeriodStepper:
    r"""The control periods of ``len(simulations)`` simulations, one row each, stepped together.

    ``simulations``: the rows' simulations (``Simulation``\ s with models of the same sizes: any morphology and
    scenario of this package), read for their constants (battery, drivers, failure rules, timing);
    ``threads``: threads of MuJoCo's physics call.  :meth:`step` runs one period of the rows it is given.
    After :meth:`relayout` the rows may be other simulations of the same sizes.
    """

    def __init__(self, simulations: Sequence, *, threads: int = 1):
        sims = list(simulations)
        if not sims:
            raise ValueError("simulations must hold at least one Simulation")
        self.threads = integer("threads", threads, 1)
        self.signature = sizes(sims[0])
        self.n = len(sims)
        self._engine: mj_batch.Batch | None = None  # made at the first step (a batch's run may not need it)
        first = sims[0].model
        self._ns = sims[0].substeps
        self._control = np.zeros((self.n, self._ns, first.nu))
        self._sensordata = np.zeros((self.n, self._ns, first.nsensordata))
        self.relayout(sims)

    def relayout(self, sims: Sequence) -> None:
        """Read the rows' per-simulation constants again (a row given another simulation of the same sizes)."""
        m, n = sims[0].model, len(sims)
        if n != self.n:
            raise ValueError(f"a stepper of {self.n} rows was given {n} simulations")

        def offset(bit) -> int:  # where a component starts in an mjSTATE_INTEGRATION row
            return mujoco.mj_stateSize(m, _INTEGRATION & (int(bit) - 1))

        self._q0, self._nqv = offset(mujoco.mjtState.mjSTATE_QPOS), m.nq + m.nv
        a0 = offset(mujoco.mjtState.mjSTATE_QFRC_APPLIED)
        a1 = offset(mujoco.mjtState.mjSTATE_XFRC_APPLIED) + mujoco.mj_stateSize(
            m, int(mujoco.mjtState.mjSTATE_XFRC_APPLIED))
        self._applied = slice(a0, a1)  # qfrc_applied and xfrc_applied, adjacent in the row
        self._w = sims[0].hold_weights  # (substeps, 1): the same for every row (same substeps)
        # the battery and drivers (each simulation's Supply, as arrays over the rows)
        self._kt = np.array([s.supply.kt for s in sims])
        self._u_open = np.array([s.supply.u_open for s in sims])
        self._r_int = np.array([s.supply.r_int for s in sims])
        self._linear = all(s.driver == "linear" for s in sims)
        r = sims[0].robot
        self._force_cols = slice(r.sensor_actuator_force, r.sensor_actuator_force + m.nu)
        # each row's battery current after each step and last set-point; the simulation's own attributes are
        # views of its row (rebound each period: a reset gives it new arrays)
        self._step_current = np.zeros((n, self._ns))
        self._i_buf = np.zeros((n, self._ns))  # work buffers of the battery update
        self._abs_torque = np.zeros((n, self._ns, m.nu))
        self._last = np.zeros((n, m.nu))
        self._step_current_rows = list(self._step_current)
        self._last_rows = list(self._last)
        if self._engine is not None:
            self._engine.set_models([s.model for s in sims])

    def _physics_engine(self, sims: Sequence) -> mj_batch.Batch:
        if self._engine is None:
            self._engine = mj_batch.Batch(sims[0].model, self.n, nthread=self.threads, persistent=True)
            self._engine.set_models([s.model for s in sims])
            self._warning_number = self._engine.warning[:, :, 1]  # (rows, warnings): the counters' "number"
        return self._engine

    def step(self, sims: Sequence, ctrls: Sequence[np.ndarray | None] | None = None,
             joint_targets: Sequence[np.ndarray | None] | None = None, *,
             rows: Sequence[int] | None = None) -> list[int]:
        """Run one control period of the rows ``rows`` (default: all) that are not done; their indices.

        ``sims``: the simulation of each row (the ones this stepper was laid out for); ``ctrls[i]``,
        ``joint_targets[i]``: row ``i``'s motor set-points and the joint angles they stand for (``None``: its
        built-in gait's; see :meth:`Simulation.advance`).
        """
        n = self.n
        live = [i for i in (range(n) if rows is None else rows) if not sims[i].done]
        if not live:
            return live
        engine = self._physics_engine(sims)
        state, get_state = engine.state, mujoco.mj_getState
        in_c, in_python = [], []
        for i in live:
            s = sims[i]
            if s.use_rollout:
                get_state(s.model, s.data, state[i], _INTEGRATION)
                in_c.append(i)
            else:
                in_python.append(i)
        if in_c:  # applied forces: those rows' physics from Python (a rollout would clear them)
            c_sel = slice(None) if len(in_c) == n else np.array(in_c, dtype=np.intp)
            applied = state[c_sel, self._applied]
            if applied.any():
                moved = set(np.flatnonzero(applied.any(axis=1)).tolist())
                in_python += [i for t, i in enumerate(in_c) if t in moved]
                in_c = [i for t, i in enumerate(in_c) if t not in moved]
        order = in_c + in_python
        j, jc = len(order), len(in_c)
        ids = np.array(order, dtype=np.intp)
        sel = slice(None) if order == list(range(n)) else ids  # every row in order (the common case): views
        # each row's period begins as the simulation says (start_period); the set-points of all rows at once
        nu = self._control.shape[2]
        start, target = np.empty((j, nu)), np.empty((j, nu))
        for row, i in enumerate(order):
            start[row], target[row] = sims[i].start_period(None if ctrls is None else ctrls[i],
                                                           None if joint_targets is None else joint_targets[i])
        control = self._control[:j]
        hold_ramp(start, target, self._w, out=control)
        self._last[sel] = control[:, -1]
        fine = self._sensordata[:j]
        failed: dict[int, str] = {}
        # the physics: the C rows in one MuJoCo call, each on its own persistent MjData, which is then copied into
        # the simulation's data (what mj_step leaves: the end state, and the positions, contacts, forces and
        # sensors of the last step, read between periods); the Python rows' steps from Python, on their data
        stopped: dict[int, list[int]] = {}  # the C rows whose MuJoCo loop stopped at a warning: their counts
        if jc:
            c_ids = ids[:jc]
            c_rows = slice(None) if jc == n else c_ids  # all rows (the common case): views, not gathers
            self._warning_number[c_rows] = 0  # each period's warnings, as rollout counts them
            try:
                engine.rollout(self._ns, control[:jc], record=("sensordata",), ids=None if jc == n else c_ids,
                               out={"sensordata": fine[:jc]})
            except mj_batch.SimulationError as exc:  # those rows kept their state; the others ran to the end
                failed = {int(i): engine.error(int(i)) for i in exc.ids}
            if self._warning_number[c_rows].any():
                counts = self._warning_number[c_ids][:, WARNING_INDEX]
                for row in np.flatnonzero(counts.any(axis=1)).tolist():
                    stopped[order[row]] = counts[row].tolist()
            copy_data = engine.get_data
            for i in in_c:
                if i not in failed:
                    copy_data(i, sims[i].data)
        for row in range(jc, j):
            i = order[row]
            message = _python_physics(sims[i], control[row], fine[row])
            if message:
                failed[i] = message
            else:
                get_state(sims[i].model, sims[i].data, state[i], _INTEGRATION)
        # the battery: U₀ − R·(mean battery current of the period), clamped to [0, U₀]
        if self._linear:
            i_fine = em.linear_step_current(fine[:, :, self._force_cols], self._kt[sel, None], out=self._i_buf[:j],
                                            work=self._abs_torque[:j])
        else:  # the PWM driver's current, per row from its record (its Supply)
            i_fine = np.zeros((j, self._ns))
            for row, i in enumerate(order):
                if i not in failed:
                    rec, k = sims[i].record, sims[i].periods_run
                    rec.step_sensors[k] = fine[row]
                    sims[i].supply.step_current(rec.force[k], rec.velocity[k], out=i_fine[row])
        i_mean = em.period_mean_current(i_fine)
        vmax = em.drive_voltage_limit(i_mean, self._u_open[sel], self._r_int[sel])
        self._step_current[sel] = i_fine
        qv = slice(self._q0, self._q0 + self._nqv)
        i_means, vmaxes = i_mean.tolist(), vmax.tolist()
        i_rows, last_rows = self._step_current_rows, self._last_rows
        for row, i in enumerate(order):
            s = sims[i]
            if i in failed:
                s.fail_period(failed[i], i_rows[i], last_rows[i])
                continue
            k = s.periods_run
            s.record.step_sensors[k] = fine[row]
            s.record.state[k] = state[i, qv]
            # the failure rules, the simulation's own (with the period's warning counts of MuJoCo's loop)
            s.finish_period(i_rows[i], i_means[row], vmaxes[row], last_rows[i], warnings=stopped.get(i))
        return live


def _python_physics(sim, ramp: np.ndarray, fine: np.ndarray) -> str:
    """One period's physics steps of ``sim`` from Python (``mj_step`` after ``mj_step``, so that applied forces
    act), the set-points ``ramp`` (substeps × nu), the sensordata after each step into ``fine``; MuJoCo's
    warnings are counted for the period (as a rollout counts them).  ``""``, or the message of the MuJoCo error
    that ended the period (the run is then diverged)."""
    m, d = sim.model, sim.data
    for w in sim.warning_stats:
        w.number = 0
    ctrl, sens, step = d.ctrl, d.sensordata, mujoco.mj_step
    try:
        for j in range(len(ramp)):
            ctrl[:] = ramp[j]
            step(m, d)
            fine[j] = sens
    except (mujoco.FatalError, ValueError) as exc:  # "engine error: mj_stackAlloc: out of memory", ...
        if isinstance(exc, ValueError) and "engine error" not in str(exc):
            # a wrong argument, not the engine: a bug to see (with its traceback), not a design to penalise
            raise RuntimeError(f"MuJoCo refused the period's arguments (a bug, not a design): {exc}") from exc
        return str(exc)
    return ""
