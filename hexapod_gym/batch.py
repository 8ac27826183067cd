"""Many simulations stepped together: one MuJoCo call per control period for a whole batch of bodies.

Every morphology compiles to a model of the same sizes (SPEC §2: the topology is fixed), so the members of
a batch — any morphologies, on any scenarios — are stepped by one call of MuJoCo's own batching,
``mujoco.batch.Batch.rollout``, per control period: the period's physics steps of every live member, in C,
with the GIL released (``advance``: on a pool of ``threads`` threads; ``run``: ``threads`` shares of the
members, each one such call per period from its own Python thread).  Between the calls each member does its own
bookkeeping with :class:`~hexapod_gym.simulation.Simulation`'s code (set-points, battery voltage, recording,
fall and divergence checks), so a member's trace is **bit for bit** the trace ``simulate`` gives it alone
(``tests/test_batch.py``).  A member that falls or diverges leaves the batch; the others go on unchanged.

Why ``mujoco.batch`` rather than ``mujoco.rollout``: ``rollout`` steps the members on one ``MjData`` per
*thread*, so a member's solver warm start (``qacc_warmstart``) at the end of a period is overwritten by the
next member's; the one-at-a-time path carries it into the next period (``Simulation._physics``), and the
constraint solver's result depends on it in the last bits.  ``mujoco.batch`` keeps each member's
``mjSTATE_INTEGRATION`` row (state, controls *and* warm start) and steps it with the same ``mj_step``.
"""

from __future__ import annotations

from collections.abc import Sequence

import mujoco
import numpy as np
from mujoco import batch as mj_batch

from ._validate import is_whole
from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .simulation import _WARNINGS, Simulation
from .trace import Trace

__all__ = ["BatchSimulation", "simulate_batch"]

_INTEGRATION = int(mujoco.mjtState.mjSTATE_INTEGRATION)
#: index of each of Simulation's warnings in MuJoCo's warning table
_WARNING_INDEX = np.array([int(getattr(mujoco.mjtWarning, f"mjWARN_{nm}")) for nm in _WARNINGS])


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
        if not is_whole(threads, minimum=1):
            raise ValueError(f"threads must be an integer in [1, inf), got {threads!r}")
        first = sims[0].model
        self._signature = self._sizes(sims[0])
        for i, s in enumerate(sims):
            self._check_member(i, s)
        self.members = list(sims)
        self.threads = int(threads)
        self._batch: mj_batch.Batch | None = None  # made at the first advance (run may not need it)
        ns, n = sims[0]._ns, len(sims)
        self._ns = ns
        self._control = np.zeros((n, ns, first.nu))
        self._sensordata = np.zeros((n, ns, first.nsensordata))

    def _engine(self) -> mj_batch.Batch:
        if self._batch is None:
            self._batch = mj_batch.Batch(self.members[0].model, len(self.members), nthread=self.threads)
            self._batch.set_models([s.model for s in self.members])
            self._warning_number = self._batch.warning[:, :, 1]  # (members, warnings): the counters' "number"
        return self._batch

    @staticmethod
    def _sizes(sim: Simulation) -> tuple:
        m = sim.model
        return mujoco.mj_stateSize(m, _INTEGRATION), m.nu, m.nsensordata, sim._ns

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

    def advance(self, ctrls: Sequence[np.ndarray | None] | None = None,
                joint_targets: Sequence[np.ndarray | None] | None = None, *,
                members: Sequence[int] | None = None) -> list[int]:
        """Run one control period of every live member; returns the indices of the members that ran.

        ``ctrls[i]``, ``joint_targets[i]``: member ``i``'s arguments of :meth:`Simulation.advance` (default,
        or ``None`` entries: its built-in gait's).  ``members``: only these (default: all); members that
        are done are skipped.
        """
        sims, n = self.members, len(self.members)
        for name, seq in (("ctrls", ctrls), ("joint_targets", joint_targets)):
            if seq is not None and len(seq) != n:
                raise ValueError(f"{name} must have one entry per member ({n}), got {len(seq)}")
        live = [i for i in (range(n) if members is None else members) if not sims[i].done]
        batched = []
        for i in live:
            s = sims[i]
            ctrl = None if ctrls is None else ctrls[i]
            targets = None if joint_targets is None else joint_targets[i]
            if not s.use_rollout or np.count_nonzero(s._qfrc_applied) or np.count_nonzero(s._xfrc_applied):
                s.advance(ctrl, targets)  # its physics from Python, alone
                continue
            self._control[len(batched)] = s._begin_period(ctrl, targets)
            mujoco.mj_getState(s.model, s.data, self._engine().state[i], _INTEGRATION)
            batched.append(i)
        if not batched:
            return live
        ids = np.array(batched, dtype=np.int32)
        j = len(batched)
        engine = self._engine()
        self._warning_number[ids] = 0  # each period's warnings, as rollout counts them
        failed: dict[int, str] = {}
        try:
            engine.rollout(self._ns, self._control[:j], record=("sensordata",), ids=ids,
                           out={"sensordata": self._sensordata[:j]})
        except mj_batch.SimulationError as exc:  # those members kept their state; the others ran to the end
            failed = {int(i): engine.error(int(i)) for i in exc.ids}
        state, warn, fine = engine.state, self._warning_number, self._sensordata
        for row, i in enumerate(batched):
            s = sims[i]
            if i in failed:
                s._engine_error(failed[i])
                continue
            s._fine[s.k] = fine[row]
            mujoco.mj_setState(s.model, s.data, state[i], _INTEGRATION)
            counts = warn[i, _WARNING_INDEX]
            for w, c in zip(s._warn_stats, counts.tolist()):
                w.number = c
            s._end_period()
        return live

    def run(self) -> list[Trace]:
        """Run every member to the end of its protocol (or to its fall/divergence); their traces, in order.

        With ``threads`` > 1 the members are split into ``threads`` contiguous shares, each a batch of its
        own stepped by its own Python thread (MuJoCo releases the GIL while it steps): the shares need not
        wait for each other at every control period, and one share's bookkeeping overlaps the others'
        physics (measured: faster than one batch on a thread pool, whose threads meet every 10 ms).
        """
        n = len(self.members)
        if self.threads == 1 or n == 1:
            while not self.done:
                self.advance()
        else:
            from concurrent.futures import ThreadPoolExecutor

            k = min(self.threads, n)
            bounds = [n * t // k for t in range(k + 1)]
            shares = [BatchSimulation(self.members[a:b], threads=1) for a, b in zip(bounds[:-1], bounds[1:])]
            with ThreadPoolExecutor(k, thread_name_prefix="hexapod-batch") as pool:
                for future in [pool.submit(share.run) for share in shares]:
                    future.result()
        return [s.trace() for s in self.members]


def simulate_batch(cases: Sequence[tuple], *, threads: int = 1, constants: PhysicalConstants = DEFAULT_CONSTANTS,
                   cycle_period_s: float | None = None, measured_cycles: int | None = None, driver: str = "linear",
                   stop_on_fall: bool = True) -> list[Trace]:
    """``simulate`` for many ``(morphology, scenario)`` pairs at once (one batch); their traces, in order.

    Each trace equals ``simulate(morphology, scenario, …)`` with the same keyword arguments, bit for bit.
    """
    sims = [Simulation(m, sc, constants=constants, cycle_period_s=cycle_period_s, measured_cycles=measured_cycles,
                       driver=driver, stop_on_fall=stop_on_fall) for m, sc in cases]
    return BatchSimulation(sims, threads=threads).run()
