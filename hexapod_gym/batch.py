"""Many simulations stepped together: one MuJoCo call per control period for a whole batch of bodies.

Every morphology compiles to a model of the same sizes (the topology is fixed), so the members of a batch —
any morphologies, on any scenarios — are the rows of one :class:`~hexapod_gym.stepper.PeriodStepper`, the
stepping core a single :class:`~hexapod_gym.simulation.Simulation` also steps through (as its one row): one
call of MuJoCo's own batching, ``mujoco.batch.Batch.rollout``, per control period for every live member, in C,
with the GIL released (``advance``: on a pool of ``threads`` threads; ``run``: ``threads`` shares of the
members, each a batch of its own stepped from its own Python thread), and the period's bookkeeping as numpy
calls over the members.  Each member's record and ``MjData`` are its own, so a member's trace is **bit for
bit** the trace ``simulate`` gives it alone (``tests/test_batch.py``).  A member that falls or diverges leaves
the batch; the others go on unchanged.

Memory: a batch's models, data and records are freed when it ends, but glibc's ``malloc`` keeps freed memory
in the arena of the thread that freed it, and the threads of a batched optimisation free into several arenas
that the next generation does not reuse, so a long batched run's resident memory grows.
:meth:`BatchSimulation.run` therefore ends with :func:`release_freed_memory` (glibc's ``malloc_trim(0)``), which
changes no result (the measurements before and after: ``benchmarks/reference/main_job_memory/``).
"""

from __future__ import annotations

import ctypes
from collections.abc import Sequence

import numpy as np

from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .simulation import Simulation
from .stepper import PeriodStepper, sizes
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

class BatchSimulation(PeriodStepper):
    r"""``Simulation``\ s stepped together: the stepper whose rows are ``members``, one ``mujoco.batch`` call per
    control period on ``threads`` threads.

    ``simulations``: members built as usual (``Simulation(morphology, scenario, …)``), all with models of
    the same sizes (any morphology and scenario of this package).  Each member stays a full
    ``Simulation``: its ``data`` holds its state after every period (the batch loads it before the call and
    writes it back after), its ``trace()`` is its record.  Members whose physics must run from Python (with
    ``use_rollout`` off, or with applied forces set in their ``data``) are stepped from Python in the same
    period; everything else about them is unchanged.
    """

    def __init__(self, simulations: Sequence[Simulation], *, threads: int = 1):
        sims = list(simulations)
        if not sims:
            raise ValueError("simulations must hold at least one Simulation")
        if not isinstance(sims[0], Simulation):
            raise ValueError(f"simulations[0] is a {type(sims[0]).__name__}, not a Simulation")
        signature = sizes(sims[0])
        for i, s in enumerate(sims):
            _check_member(i, s, signature)
        self.members = sims
        super().__init__(sims, threads=threads)

    def set_member(self, i: int, sim: Simulation) -> None:
        """Put ``sim`` in member ``i``'s place (a simulation rebuilt for another morphology, say)."""
        if not (isinstance(i, int) and 0 <= i < len(self.members)):
            raise ValueError(f"member index must be an integer in [0, {len(self.members) - 1}], got {i!r}")
        _check_member(i, sim, self.signature)
        self.members[i] = sim
        self.relayout(self.members)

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
        are done are skipped.  The period is :meth:`PeriodStepper.step`'s over the members.
        """
        n = len(self.members)
        for name, seq in (("ctrls", ctrls), ("joint_targets", joint_targets)):
            if seq is not None and len(seq) != n:
                raise ValueError(f"{name} must have one entry per member ({n}), got {len(seq)}")
        return self.step(self.members, ctrls, joint_targets, rows=members)

    def advance_to_end(self) -> None:
        """Advance every member to the end of its protocol (or to its fall/divergence), on this thread."""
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
            self.advance_to_end()
        else:
            from concurrent.futures import ThreadPoolExecutor

            bounds = contiguous_bounds(n, min(self.threads, n))
            shares = [BatchSimulation(self.members[a:b], threads=1) for a, b in zip(bounds[:-1], bounds[1:])]
            with ThreadPoolExecutor(len(shares), thread_name_prefix="hexapod-batch") as pool:
                for future in [pool.submit(share.advance_to_end) for share in shares]:
                    future.result()
        traces = [s.trace() for s in self.members]
        release_freed_memory()  # the batch's MuJoCo data, freed as it went, back to the OS (module docstring)
        return traces


def _check_member(i: int, sim, signature: tuple) -> None:
    if not isinstance(sim, Simulation):
        raise ValueError(f"simulations[{i}] is a {type(sim).__name__}, not a Simulation")
    if sizes(sim) != signature:
        raise ValueError(f"simulations[{i}] has a model of other sizes than simulations[0]; a batch needs "
                         "one topology (the same robot model family and timing)")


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
