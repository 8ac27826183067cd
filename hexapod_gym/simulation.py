"""The simulation loop: gait targets in, 100 Hz trace out (paper §3).

Per control period (10 ms): the drives move their set-points linearly to the period's new motor
set-points over the period's physics steps (20 of 0.5 ms; the dcmotor PD runs inside each step, in C; they are one
call of MuJoCo's batched rollout), and the state is copied into pre-allocated buffers: the body and joint state once
per period (100 Hz, paper §3), the motor torques and speeds after every physics step, so that the energy
integrates the battery power at the physics rate and each period's peak drive voltage (the saturation flag) is
exact.  (With the interpolated set-points the currents are smooth; with set-points stepped each period, a
sample at the period's end would miss the current spike of each step.)
Then the battery voltage of the next period is set from this period's battery current,
``U_bat = U₀ − R_int·I_sum``, as the clamp of every drive (a 10 ms zero-order hold of the battery sag; the
drives react to it within one control period).

A run ends early, flagged, when the body touches the ground or tilts by more than 45° from its
slope-aligned orientation (a fall), or, as diverged, when MuJoCo reports an unstable integration (its
reset), drops contacts or constraints (arena full), raises an engine error, or the state stops being
finite.  It never raises for a valid morphology.

Between periods the ``MjData`` may be read (rendering, observations) and its state changed (a push through
``qvel``, ``data.qfrc_applied``/``data.xfrc_applied``: periods with applied forces are stepped from Python,
since MuJoCo's rollout would clear them); its warning counters count one period.  A ``Simulation`` cannot be
copied or pickled (its buffers are views of the model and data): build another one.

The stepping itself is :class:`hexapod_gym.stepper.PeriodStepper`'s, the one stepping core: a ``Simulation`` is
a stepper of one row, and ``hexapod_gym.batch.BatchSimulation`` the stepper over many (one MuJoCo call per period
for all of them).  The stepper begins and ends each row's period through the simulation's public halves,
:meth:`Simulation.start_period` and :meth:`Simulation.finish_period` (or :meth:`Simulation.fail_period`).
"""

from __future__ import annotations

import math
from collections.abc import Sequence

import mujoco
import numpy as np

from . import electromechanics as em, mujoco_warnings
from ._validate import integer
from .constants import DEFAULT_CONSTANTS, PhysicalConstants
from .failures import WARNINGS, FailureRules, tilt_cosine
from .gait import GaitPlan, plan_gait
from .model import RobotModel, build_model, differential_matrix
from .morphology import Morphology
from .recording import STATE_SPEC, Record
from .scenario import Scenario
from .stepper import PeriodStepper, hold_ramp
from .trace import Trace

__all__ = ["Simulation", "simulate", "joint_to_motor", "tilt_cosine"]


def joint_to_motor(angles: np.ndarray, constants: PhysicalConstants) -> np.ndarray:
    """Motor-shaft angle set-points ``(…, 24)`` from joint angles ``(…, 6, 4)`` [rad].

    Per leg: body module ``N·q4``; differential ``N·g·(ψ + α)`` and ``N·g·(ψ − α)``; knee ``N·β``.
    """
    n = constants.motor.gear_ratio
    G = differential_matrix(constants.drive.differential_coefficient)
    q4, psi, alpha, beta = (angles[..., i] for i in range(4))
    out = np.stack([q4, G[0, 0] * psi + G[0, 1] * alpha, G[1, 0] * psi + G[1, 1] * alpha, beta], axis=-1)
    return (n * out).reshape(out.shape[:-2] + (24,))


class Simulation:
    """One evaluation's physics, steppable one control period at a time (used by ``simulate`` and the envs).

    Its parts, each in its own module: the stepping (``stepper.PeriodStepper``, of one row: set-point ramps,
    MuJoCo's physics, the period's bookkeeping), the battery and drivers (``electromechanics.Supply``), the
    record (``recording.Record``) and the fall and divergence rules (``failures.FailureRules``).  Read it
    through ``state``, ``period_sensors``, ``drive_torques``, ``period_power``, ``drive_voltage_limit``,
    ``periods_run``, ``termination``/``error`` and ``trace()``.
    """

    def __init__(self, morphology: Morphology, scenario: Scenario = Scenario(), *,
                 constants: PhysicalConstants = DEFAULT_CONSTANTS, cycle_period_s: float | None = None,
                 measured_cycles: int | None = None, driver: str = "linear", stop_on_fall: bool = True):
        mujoco_warnings.install()  # MuJoCo's warnings through Python's warnings; no MUJOCO_LOG.TXT in the cwd
        #: the battery and drivers (it checks ``driver``, before the model is built)
        self.supply = em.Supply(constants, driver)
        if measured_cycles is not None:
            measured_cycles = integer("measured_cycles", measured_cycles, 1)
        if cycle_period_s is not None and not (math.isfinite(cycle_period_s) and cycle_period_s > 0):
            raise ValueError(f"cycle_period_s must be a positive number of seconds, got {cycle_period_s!r}")
        self.morphology = Morphology.coerce(morphology)
        if not isinstance(scenario, Scenario):
            raise TypeError(f"scenario must be a hexapod_gym.Scenario, got {type(scenario).__name__} {scenario!r:.60} "
                            "(a name or an id: hexapod_gym.scenarios.scenario_by_name / scenario_by_id)")
        self.scenario = scenario
        self.constants = constants
        self.driver = driver
        self.stop_on_fall = stop_on_fall
        #: Run each period's physics steps through MuJoCo's ``rollout`` (C) rather than a Python loop.
        self.use_rollout = True
        self.robot: RobotModel = build_model(self.morphology, scenario, constants)
        self.plan: GaitPlan = plan_gait(self.morphology, scenario, self.robot.layout, constants,
                                        period_s=cycle_period_s, measured_cycles=measured_cycles)
        p = self.plan
        #: the built-in gait's joint angles of each period (n, 6 legs, (q4, ψ, α, β)) [rad]
        self.planned_angles = np.stack([p.body_module, p.swing, p.lift, p.knee], axis=-1)
        self.ctrl_plan = joint_to_motor(self.planned_angles, constants)  # (n, 24)
        #: physics steps per control period
        self.substeps = ns = constants.simulation.substeps
        #: the first-order hold's weights, (substeps, 1): physics step j of a period reaches (j + 1)/substeps of the
        #: way from the period's start set-point to its target
        self.hold_weights = (np.arange(1, ns + 1) / ns)[:, None]
        self._ramp_plan: np.ndarray | None = None  # made when first asked for (the stepping ramps each period)
        self._stepper: PeriodStepper | None = None  # this simulation's stepper of one row, made at its first advance
        self.model = self.robot.model
        #: the fall and divergence rules
        self.rules = FailureRules.of(self.model.nq, self.robot.ground_normal, self.robot.sensor_body_contact,
                                     constants, stop_on_fall)
        # the drives' live voltage clamp: a view of the dcmotor's Vmax in the model (actuator_gainprm[:, 7])
        self._vmax_live = self.model.actuator_gainprm[:, 7]
        self.reset()

    # ------------------------------------------------------------------ state
    def reset(self) -> None:
        m, r, c = self.model, self.robot, self.constants
        if getattr(self, "data", None) is None:
            self.data = mujoco.MjData(m)
        d = self.data
        mujoco.mj_resetData(m, d)
        d.qpos[0:3] = r.torso_pos0
        d.qpos[3:7] = r.torso_quat0
        first = self.planned_angles[0]
        d.qpos[r.qpos_body_module] = first[:, 0]
        d.qpos[r.qpos_swing] = first[:, 1]
        d.qpos[r.qpos_lift] = first[:, 2]
        d.qpos[r.qpos_knee] = first[:, 3]
        self._vmax_live[:] = c.battery.open_circuit_voltage
        mujoco.mj_forward(m, d)
        self._qpos0 = d.qpos.copy()
        self._qvel0 = d.qvel.copy()
        n, ns = self.plan.n_samples, c.simulation.substeps
        #: the record of the run: one row per control period
        self.record = Record(r, n, ns, self.planned_angles)
        self._power = np.zeros(0)  # period_power, computed when asked for
        self._i_mean = 0.0  # mean battery current of the last period [A]
        #: control periods run and recorded so far (the index of the next one)
        self.periods_run = 0
        self.termination = ""
        self.error = ""
        self._last_ctrl = self.ctrl_plan[0].copy()
        self._following_plan = True  # the last period followed the built-in plan (its precomputed ramp applies)
        self._step_current = np.zeros(ns)  # battery current of each physics step of the period [A]
        self._abs_torque = np.zeros((ns, m.nu))
        #: MuJoCo's warning statistics of the ``WARNINGS`` in ``data`` (their ``number`` counts one period)
        self.warning_stats = [d.warning[int(getattr(mujoco.mjtWarning, f"mjWARN_{nm}"))] for nm in WARNINGS]

    @property
    def state(self) -> np.ndarray:
        """(qpos, qvel) at the end of each control period, (n_samples, nq + nv); rows from ``periods_run`` on
        are not yet simulated."""
        return self.record.state

    @property
    def period_sensors(self) -> np.ndarray:
        """MuJoCo's sensordata at the end of each control period, (n_samples, nsensordata), read-only; rows
        from ``periods_run`` on are not yet simulated."""
        return self.record.period_end_sensors_view

    @property
    def drive_torques(self) -> np.ndarray:
        """Motor-shaft torque of each of the 24 drives after every physics step [N·m], (n_samples, substeps, 24),
        read-only (MuJoCo's actuator-force sensors); rows from ``periods_run`` on are not yet simulated."""
        return self.record.force_view

    @property
    def drive_speeds(self) -> np.ndarray:
        """Motor-shaft speed of each of the 24 drives after every physics step [rad/s], (n_samples, substeps, 24),
        read-only (MuJoCo's actuator-velocity sensors); rows from ``periods_run`` on are not yet simulated."""
        return self.record.velocity_view

    @property
    def period_voltage_limits(self) -> np.ndarray:
        """The drives' voltage clamp in each control period [V], (n_samples,), read-only; rows from
        ``periods_run`` on are not yet simulated."""
        return self.record.voltage_limit_view

    @property
    def drive_voltage_limit(self) -> float:
        """The drives' voltage clamp for the next control period [V] (the battery's terminal voltage at the last
        period's mean current)."""
        return float(self._vmax_live[0])

    @property
    def state_spec(self) -> int:
        """The ``mujoco.mjtState`` bits of a row of ``state`` (qpos and qvel), for ``mj_getState``/``mj_setState``."""
        return STATE_SPEC

    @property
    def ramp_plan(self) -> np.ndarray:
        """Each period's per-physics-step set-points along the built-in plan (first-order hold), (n, ns, 24):
        period ``k`` goes from ``ctrl_plan[k − 1]`` (``ctrl_plan[0]`` for the first) to ``ctrl_plan[k]``.  Made
        on first use (n × substeps × 24 floats); the stepping computes each period's ramp with the same formula
        (``hold_ramp``), so ``ramp_plan[k]`` is, bit for bit, what period ``k`` applies along the plan."""
        if self._ramp_plan is None:
            previous = np.vstack([self.ctrl_plan[:1], self.ctrl_plan[:-1]])
            ramp = hold_ramp(previous, self.ctrl_plan, self.hold_weights)
            # rollout reads its controls only if they are C-contiguous float64 (else it copies them)
            if not (ramp[0].flags.c_contiguous and ramp.dtype == np.float64):
                raise RuntimeError("the ramp plan must be C-contiguous float64 rows (rollout would copy them)")
            self._ramp_plan = ramp
        return self._ramp_plan

    def __reduce_ex__(self, protocol):
        raise TypeError("a Simulation cannot be copied or pickled (its buffers are views of its MjModel and MjData); "
                        "build another one: Simulation(morphology, scenario, ...)")

    @property
    def done(self) -> bool:
        return self.periods_run >= self.plan.n_samples or self.termination != ""

    # ------------------------------------------------------------------ stepping
    def advance(self, ctrl: np.ndarray | None = None, joint_targets: np.ndarray | None = None) -> None:
        """Run one control period towards the motor set-points ``ctrl`` (default: the built-in gait's).

        ``joint_targets`` (6, 4): the joint angles ``ctrl`` stands for, recorded in the trace as the desired
        angles (default: the built-in gait's).  The drives interpolate linearly from the previous set-point
        to the new one over the period's physics steps (first-order hold), as a servo running faster than
        its trajectory generator does.  A period that diverges is not recorded.
        """
        if self._stepper is None:
            self._stepper = PeriodStepper([self])
        self._stepper.step([self], None if ctrl is None else [ctrl],
                           None if joint_targets is None else [joint_targets])

    # A period in three parts: start_period (its set-points), the physics (a stepper's one call for all its rows),
    # then finish_period or fail_period.  The stepper (this simulation's own, or a batch's) runs all three.
    def start_period(self, ctrl: np.ndarray | None = None,
                     joint_targets: np.ndarray | None = None) -> tuple[np.ndarray, np.ndarray]:
        """Begin the next period towards ``ctrl`` (``None``: the built-in gait's set-point): record the joint
        targets and the period's drive voltage limit; ``(start, target)``, the set-points the period ramps
        between (first-order hold: step ``j`` reaches ``start + hold_weights[j]·(target − start)``).  Along the
        plan the ramp is the plan's own (``ramp_plan[k]``); off the plan, it starts from the last set-point
        applied."""
        k, rec = self.periods_run, self.record
        if joint_targets is not None:
            rec.targets[k] = joint_targets
        rec.voltage_limit[k] = self._vmax_live[0]
        if ctrl is None and self._following_plan:
            return self.ctrl_plan[max(k - 1, 0)], self.ctrl_plan[k]
        self._following_plan = ctrl is None
        return self._last_ctrl, self.ctrl_plan[k] if ctrl is None else ctrl

    def finish_period(self, step_current: np.ndarray, mean_current: float, voltage_limit: float,
                      last_ctrl: np.ndarray, *, check: bool = True, warnings: Sequence[int] | None = None) -> None:
        """End the period just run, once its record row holds its state and sensors: keep the battery current of
        each of its physics steps and their mean [A] (the period's power), set the next period's drive voltage
        limit [V] and the last set-point applied (the next ramp's start off the plan), count the period, and
        apply the failure rules to it (``check``; with ``warnings``, MuJoCo's warning counts of the period, in
        ``failures.WARNINGS`` order, when they were counted elsewhere)."""
        k = self.periods_run
        self._step_current, self._i_mean, self._last_ctrl = step_current, mean_current, last_ctrl
        self._vmax_live[:] = voltage_limit
        self.periods_run = k + 1
        if warnings is not None:
            for w, c in zip(self.warning_stats, warnings):
                w.number = c
        if check:
            self._check(self.record.state[k], self.record.step_sensors[k, -1])

    def fail_period(self, message: str, step_current: np.ndarray | None = None,
                    last_ctrl: np.ndarray | None = None) -> None:
        """End the run as diverged after MuJoCo raised in the period's physics (the period is not recorded)."""
        if step_current is not None:
            self._step_current = step_current
        if last_ctrl is not None:
            self._last_ctrl = last_ctrl
        self.error = message
        self.termination = "diverged"
        self._step_current[:] = 0.0
        self._i_mean = 0.0

    def _check(self, state: np.ndarray, sensors: np.ndarray) -> None:
        """Apply the failure rules to the period just recorded (``state``: its (qpos, qvel), ``sensors``: its
        last sensordata); a diverged period is dropped."""
        termination, error, drop = self.rules.judge(self.data.time, self.periods_run, state, sensors,
                                                    self.warning_stats)
        if termination:
            self.termination, self.error = termination, error
            if drop:
                self.periods_run -= 1  # not a sample of this robot

    # ------------------------------------------------------------------ reading
    @property
    def period_power(self) -> np.ndarray:
        """Mean battery power ``U_bat·I_sum`` of each recorded control period [W], (k,): the product after
        every physics step averaged over the period (computed from the record when asked for; the loop itself
        only needs each period's mean current, for the next period's battery voltage)."""
        done = len(self._power)  # never more than k: a dropped period is dropped before anyone asks
        if done < self.periods_run:
            rec = self.record
            i = self.supply.step_current(rec.force[done:self.periods_run], rec.velocity[done:self.periods_run])
            self._power = np.concatenate([self._power, self.supply.period_power(i)])
        return self._power

    def last_period_power(self) -> float:
        """Mean battery power of the period just run [W], ``U₀·Ī − R·mean(i²)`` from its currents after each
        physics step: ``period_power[-1]`` up to rounding, without recomputing (the envs' per-step rewards;
        0 after a period that raised, the dropped period's power after one that diverged)."""
        return self.supply.last_power(self._step_current, self._i_mean)

    def run(self) -> Trace:
        """Run to the end of the protocol (or to a fall/divergence) and return the trace."""
        advance = self.advance
        while not self.done:
            advance()
        return self.trace()

    def trace(self) -> Trace:
        r, p, k, rec = self.robot, self.plan, self.periods_run, self.record
        warnings = {}
        for nm in WARNINGS:
            cnt = self.data.warning[getattr(mujoco.mjtWarning, f"mjWARN_{nm}")].number
            if cnt:
                warnings[nm] = int(cnt)
        return Trace(
            morphology=self.morphology, scenario=self.scenario, constants=self.constants, driver=self.driver,
            time=p.time[:k], measure_start=p.measure_start, measure_stop=min(p.measure_stop, k),
            planned_stop=p.measure_stop,
            qpos=rec.qpos[:k], qvel=rec.qvel[:k], actuator_force=rec.force[:k],
            actuator_velocity=rec.velocity[:k], sensordata=rec.period_end_sensors[:k], qpos_initial=self._qpos0,
            qvel_initial=self._qvel0, drive_voltage_limit=rec.voltage_limit[:k], period_power=self.period_power,
            desired_angles=rec.targets[:k], ik_failed=p.ik_failed[:k], stance=p.stance[:k],
            total_mass=r.total_mass, commanded_speed=p.commanded_speed,
            slope_rotation=r.slope_rotation.copy(), nominal_quat=r.torso_quat0.copy(),
            qpos_joint_index=np.stack([r.qpos_body_module, r.qpos_swing, r.qpos_lift, r.qpos_knee], axis=-1),
            qpos_foot_index=r.qpos_foot.copy(),
            sensor_foot_touch=r.sensor_foot_touch.copy(), sensor_body_contact=r.sensor_body_contact,
            termination=self.termination, warnings=warnings,
        )


def simulate(morphology: Morphology | dict | None = None, scenario: Scenario = Scenario(), *,
             constants: PhysicalConstants = DEFAULT_CONSTANTS, cycle_period_s: float | None = None,
             measured_cycles: int | None = None, driver: str = "linear", stop_on_fall: bool = True) -> Trace:
    """Simulate one morphology on one scenario through the whole protocol; returns the 100 Hz ``Trace``.

    ``morphology``: a ``Morphology``, a mapping of any subset of parameter names, a 19-vector, or
    ``None`` for the initial structure.  ``cycle_period_s`` and ``measured_cycles`` default to the
    constants' protocol.  ``driver``: ``"linear"`` (battery current Σ|i|) or ``"pwm"``.
    """
    return Simulation(morphology, scenario, constants=constants, cycle_period_s=cycle_period_s,
                      measured_cycles=measured_cycles, driver=driver, stop_on_fall=stop_on_fall).run()
