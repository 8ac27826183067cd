"""The Szabad(ka)-III Gymnasium environment: one scenario, the morphology given at ``reset``."""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import replace
from typing import Any

import gymnasium as gym
import mujoco
import numpy as np
from gymnasium import spaces

from .._numerics import cos, dot, sin
from .._validate import real
from ..electromechanics import joint_torque, saturated
from ..fitness import (
    EvaluationSettings,
    ScenarioResult,
    normalised_terms,
    reference_objectives,
    score_trace,
    trace_objectives,
)
from ..gait import protocol_steps
from ..morphology import PARAMETER_NAMES, Morphology
from ..objectives import JOINT_READINGS, Objectives, selected_units
from ..scenario import Scenario
from ..simulation import Simulation, joint_to_motor
from ..trace import rpy_of

__all__ = ["SzabadkaEnv", "checked_action"]


def checked_action(a: np.ndarray, space: spaces.Box, control: str) -> np.ndarray:
    """``a`` (one action, or a stack of them) as floats, refused if not finite or outside ``space`` (1e-6 slack)."""
    a = a.astype(float)
    lo, hi = space.low, space.high
    if not np.all(np.isfinite(a)):
        raise ValueError("action must be finite")
    if np.any(a < lo - 1e-6) or np.any(a > hi + 1e-6):
        raise ValueError(f"action outside the action space [{lo.min():g}, {hi.max():g}] (control={control!r})")
    return a

_N_OBS = 67
_N_LINEAR = 59  # observations 0–58: a linear map of (qpos, qvel)
#: The observe buffer starts with the slope-frame body position, computed with them (the kernels read it).
N_POSITION = 3


class SzabadkaEnv(gym.Env):
    r"""
    ## Description
    The Szabad(ka)-III hexapod of Burkus et al. (*Machines* 2022, 10, 466) walking one scenario with its
    built-in gait (ripple by default) and its electromechanics: 24 identical DC motor–reductor units
    (12 of them in six differential gear drives), a voltage-mode position controller per motor and a
    battery with internal resistance.  The **morphology** — the paper's 19 structural, spring-damper and
    gait parameters — is chosen at ``reset(options={"morphology": ...})``; the model is rebuilt for it.
    With the zero action, an episode is one evaluation of the paper's protocol (settle, one warm-up gait
    cycle, ``measured_cycles`` measured cycles) and its return is **minus the paper's fitness** (Eq. 12)
    of that morphology in that scenario.

    ## Action Space
    ``Box(-1, 1, (24,), float32)`` with ``control="residual"`` (default): offsets added to the built-in
    gait's joint targets, ``action_scale`` radians per unit (default 0.2 rad); the zero action is the
    built-in gait exactly.  With ``control="joint"``: the joint targets themselves [rad], bounded by the
    joint working ranges.  Order (both modes): for each leg ``L1 L2 L3 R1 R2 R3`` (front, middle, rear;
    left, right) the joints ``body_module`` (4th DOF), ``swing``, ``lift``, ``knee``.

    An action outside the space, not finite, or of booleans raises ``ValueError``; nothing is clipped.  (Ant-v5
    passes any action to MuJoCo, which clamps it to the actuators' control range without a word.)  Here the
    episode return is a fitness, and a design or a policy scored on actions other than those it sent would be
    scored on something it did not do; an agent whose policy outputs an unbounded distribution clips on its side
    (``np.clip(a, env.action_space.low, env.action_space.high)``, or Gymnasium's ``ClipAction`` wrapper).

    ## Observation Space
    ``Box(-inf, inf, (67,), float64)``:

    | Num   | Observation                                                      | Unit  |
    |-------|------------------------------------------------------------------|-------|
    | 0     | body height above the ground (along the ground normal)           | m     |
    | 1–4   | body orientation relative to the slope-aligned nominal (w,x,y,z) | -     |
    | 5–7   | body linear velocity, slope frame (along slope, lateral, normal) | m/s   |
    | 8–10  | body angular velocity, body frame                                | rad/s |
    | 11–34 | joint angles, 6 legs × (body_module, swing, lift, knee)          | rad   |
    | 35–58 | joint angular velocities, same order                             | rad/s |
    | 59–64 | foot contact (1 if the foot presses on the ground, else 0), legs | -     |
    | 65–66 | gait phase φ as (sin 2πφ, cos 2πφ); φ = 0 while settling         | -     |

    With ``observe_morphology=True`` the observation is ``Box(-inf, inf, (86,), float64)``: observations 67–85 are
    the body's 19 parameters in ``PARAMETER_NAMES`` order, mapped linearly from the paper's search box to
    ``[-1, 1]`` (lower limit −1, upper +1; a value outside the box maps outside, unclipped —
    ``envs.bodies.normalised_morphology``).

    ## Rewards
    ``reward="fitness"`` (default): per-step terms whose sum over the episode is **−fitness** of the
    scenario (paper Eq. 12; objective set and weights configurable, Eq. 11).  Steps before the measured
    window earn 0.  Step m of the window's N earns ``−(F_m − F_{m−1})`` with ``F_m = (m/N)·e_m`` and
    ``e_m`` the fitness of the window so far from running sums (energy per metre, RMS rotation, spread of
    the units' RMS torques, IK failures, mass, translation — see ``envs/running_fitness.py``); the terms
    are in ``info`` as ``reward_<objective>``.  The last step adds what only the whole window decides: the
    vibration term, if weighted (``info["reward_vibration"]``), or, for a run that fell, diverged or made no
    progress, its penalty in place of the estimate (``fall_penalty·(2 − completed fraction)``,
    ``info["reward_penalty"]``); then ``info["reward_correction"]``, the rounding between the sum of the
    rewards and the fitness (≤ 1e-9·fitness, tested).  A fall ends the episode (terminated).

    ``reward="dense"``: a shaped locomotion reward for RL, each step
    ``forward·Δx/(v_cmd·Δt) − energy·P/P_ref − rotation·(|roll| + |pitch|)/0.1 rad − fall·[fell]`` with
    ``P_ref = 100 W``; coefficients in ``dense_weights`` (default forward 1, energy 0.2, rotation 0.2,
    fall 10); its terms are in ``info``.

    ## Starting State
    The nominal pose of the gait's first sample, at rest, the body at ``body_height`` above the (tilted) ground.
    With ``reset_noise_scale`` = s > 0 (Ant-v5's argument), ``reset`` adds ``U(−s, s)`` [rad] to the 24 joint angles
    and ``s·N(0, 1)`` [rad/s] to the 24 joint speeds, drawn from the env's ``np_random`` (seeded by
    ``reset(seed=…)``); the default 0 keeps the paper's deterministic protocol, so that the return is the fitness.

    The body of an episode, in this order of precedence: ``reset(options={"morphology": m})`` (this reset only);
    else, with ``morphology_sampler``, a body drawn from ``np_random`` at every reset (``"uniform"`` over the
    search box, ``"near-initial"`` within ±10 % of each box width around the initial structure, or a callable
    ``(np_random) -> morphology``: the same ``reset(seed=…)`` draws the same bodies); else the current body.

    ## Episode End
    Truncated after the last measured sample; terminated when the body touches the ground, tilts more
    than 45° from its nominal orientation, or the simulation diverges.  The final ``info`` carries
    ``objectives`` (a dict), ``fitness``, ``flags`` and, unless ``trace_in_info=False``, ``trace``: the
    episode's :class:`~hexapod_gym.trace.Trace` (numpy arrays: the state at the 100 Hz control rate, the drives
    at the physics rate, 2 kHz on the default 0.5 ms step; its ``to_frame()`` is the pandas DataFrame of the
    outputs, built only when asked for).  An async vector env pickles the trace to send it: pass
    ``trace_in_info=False`` where it is not needed.

    ``spec.max_episode_steps`` is registered as this length for the default protocol (the id's scenario, 3 measured
    cycles), computed from the gait plan: a longer protocol (``measured_cycles`` > 3, a longer ``cycle_period_s``)
    needs ``gym.make(..., max_episode_steps=env.unwrapped.episode_steps)`` (or ``-1``), or Gymnasium's
    ``TimeLimit`` cuts the episode before its fitness; ``gym.make`` warns when that would happen.

    ## Gymnasium
    ``env.unwrapped.model`` / ``.data``: the current ``MjModel`` / ``MjData`` (after ``reset``; a reset with a new
    morphology builds new ones).  Render modes ``rgb_array``, ``depth_array``, ``rgbd_tuple`` and ``human``, from
    ``camera_name`` (default the body-tracking camera ``"track"``) or ``camera_id`` (``-1``: the free camera), as
    in MuJoCo's Gymnasium envs.  ``pickle`` / ``copy.deepcopy`` work at any time (as Gymnasium's ``EzPickle``):
    the copy is rebuilt from the constructor arguments and the current morphology, and needs a ``reset``; the
    episode in progress, the random generator's state and the renderer are not carried over.

    ## Arguments
    | Argument             | Default       | Meaning                                                      |
    |----------------------|---------------|--------------------------------------------------------------|
    | ``slope_deg``        | 0             | ground slope, + uphill [deg]                                 |
    | ``payload_kg``       | 0             | payload on the body [kg]                                     |
    | ``friction``         | 2.0           | foot–ground friction coefficient (non-slip; the paper's 1.0 slides) |
    | ``gait``             | ``"ripple"``  | ``ripple``, ``tripod`` or ``wave``                           |
    | ``morphology``       | initial       | the morphology before any ``reset`` option                   |
    | ``measured_cycles``  | 3             | measured gait cycles                                         |
    | ``cycle_period_s``   | 1.10          | gait cycle period [s]                                        |
    | ``weights``          | Eq. 12        | objective → weight (Eq. 11), keys: ``objectives.OBJECTIVE_NAMES`` |
    | ``settings``         | ``EvaluationSettings()``| full evaluation settings (the three above override it)       |
    | ``control``          | ``"residual"``| ``residual`` or ``joint``                                    |
    | ``action_scale``     | 0.2           | residual radians per action unit                             |
    | ``reward``           | ``"fitness"`` | ``fitness`` or ``dense``                                     |
    | ``dense_weights``    | see above     | coefficients of the dense reward                             |
    | ``reset_noise_scale``| 0.0           | noise on the initial joint angles and speeds (Starting State)|
    | ``render_mode``      | None          | ``rgb_array``, ``depth_array``, ``rgbd_tuple`` or ``human``  |
    | ``width``, ``height``| 480, 360      | render size [px]                                             |
    | ``camera_id``        | None          | camera index (``-1``: free camera); not with ``camera_name`` |
    | ``camera_name``      | ``"track"``   | a camera of the model: ``track`` (follows the body)          |
    | ``trace_in_info``    | True          | put the episode's ``Trace`` in the final ``info``            |
    | ``observe_morphology``| False        | append the normalised 19 parameters to the observation       |
    | ``morphology_sampler``| None         | ``"uniform"``, ``"near-initial"`` or a callable: a body per reset |
    """

    metadata = {"render_modes": ["human", "rgb_array", "depth_array", "rgbd_tuple"], "render_fps": 100}

    def __init__(self, slope_deg: float = 0.0, payload_kg: float = 0.0, friction: float | None = None,
                 gait: str = "ripple", *, morphology=None, measured_cycles: int | None = None,
                 cycle_period_s: float | None = None, weights: Mapping[str, float] | None = None,
                 settings: EvaluationSettings | None = None, control: str = "residual", action_scale: float = 0.2,
                 reward: str = "fitness", dense_weights: Mapping[str, float] | None = None,
                 reset_noise_scale: float = 0.0, render_mode: str | None = None, width: int = 480,
                 height: int = 360, trace_in_info: bool = True, camera_id: int | None = None,
                 camera_name: str | None = None, observe_morphology: bool = False, morphology_sampler=None):
        # the constructor's arguments, for pickling (EzPickle-style; see __getstate__)
        self._init_kwargs = dict(slope_deg=slope_deg, payload_kg=payload_kg, friction=friction, gait=gait,
                                 morphology=morphology, measured_cycles=measured_cycles,
                                 cycle_period_s=cycle_period_s, weights=weights, settings=settings, control=control,
                                 action_scale=action_scale, reward=reward, dense_weights=dense_weights,
                                 reset_noise_scale=reset_noise_scale, render_mode=render_mode, width=width,
                                 height=height, trace_in_info=trace_in_info, camera_id=camera_id,
                                 camera_name=camera_name, observe_morphology=observe_morphology,
                                 morphology_sampler=morphology_sampler)
        scen_kw = dict(slope_deg=slope_deg, payload_kg=payload_kg, gait=gait)
        if friction is not None:
            scen_kw["friction"] = friction
        self.scenario = Scenario(**scen_kw)
        s = settings if settings is not None else EvaluationSettings()
        if measured_cycles is not None:
            s = replace(s, measured_cycles=measured_cycles)
        if cycle_period_s is not None:
            s = replace(s, cycle_period_s=cycle_period_s)
        if weights is not None:
            s = s.with_weights(weights)
        self.settings = s
        self.constants = s.constants
        if control not in ("residual", "joint"):
            raise ValueError(f"control {control!r} is unknown; valid: 'residual', 'joint'")
        if reward not in ("fitness", "dense"):
            raise ValueError(f"reward {reward!r} is unknown; valid: 'fitness', 'dense'")
        action_scale = real("action_scale", action_scale, 0, low_open=True, unit="rad")
        reset_noise_scale = real("reset_noise_scale", reset_noise_scale, 0, 0.5, high_open=True, unit="rad")
        if render_mode is not None and render_mode not in self.metadata["render_modes"]:
            raise ValueError(f"render_mode {render_mode!r} is unknown; valid: {self.metadata['render_modes']}")
        for name, v in (("width", width), ("height", height)):
            if (isinstance(v, bool) or not isinstance(v, int)
                    or not (16 <= v <= 1920 if name == "width" else 16 <= v <= 1080)):
                raise ValueError(f"{name} must be an integer in [16, {1920 if name == 'width' else 1080}] px, "
                                 f"got {v!r}")
        self.control = control
        self.action_scale = float(action_scale)
        self.reward_mode = reward
        dw = {"forward": 1.0, "energy": 0.2, "rotation": 0.2, "fall": 10.0}
        if dense_weights:
            unknown = set(dense_weights) - set(dw)
            if unknown:
                raise ValueError(f"unknown dense reward term(s) {sorted(unknown)}; valid: {sorted(dw)}")
            for k, v in dense_weights.items():
                if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                    raise ValueError(f"dense_weights[{k!r}] must be a finite number, got {v!r}")
                dw[k] = float(v)
        self.dense_weights = dw
        self.reset_noise_scale = float(reset_noise_scale)
        self.render_mode = render_mode
        self.width, self.height = width, height
        self.trace_in_info = trace_in_info
        if camera_id is not None and camera_name is not None:
            raise ValueError("give camera_id or camera_name, not both")
        if camera_id is not None and (isinstance(camera_id, bool) or not isinstance(camera_id, int) or camera_id < -1):
            raise ValueError(f"camera_id must be an integer ≥ -1 (-1: the free camera), got {camera_id!r}")
        if camera_name is not None and not isinstance(camera_name, str):
            raise ValueError(f"camera_name must be a string, got {camera_name!r}")
        self.camera_id, self.camera_name = camera_id, camera_name

        lim = self.constants.joint_limits
        if control == "residual":
            self.action_space = spaces.Box(-1.0, 1.0, shape=(24,), dtype=np.float32)
        else:
            lo = np.tile([lim.body_module[0], lim.swing[0], lim.lift[0], lim.knee[0]], 6)
            hi = np.tile([lim.body_module[1], lim.swing[1], lim.lift[1], lim.knee[1]], 6)
            self.action_space = spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
        if not isinstance(observe_morphology, bool):
            raise ValueError(f"observe_morphology must be True or False, got {observe_morphology!r}")
        from .bodies import morphology_sampler as as_sampler

        self.observe_morphology = observe_morphology
        self.morphology_sampler = as_sampler(morphology_sampler)
        n_obs = _N_OBS + (len(PARAMETER_NAMES) if observe_morphology else 0)
        self.observation_space = spaces.Box(-np.inf, np.inf, shape=(n_obs,), dtype=np.float64)
        self._morphology_obs = np.zeros(0)

        self.morphology = Morphology.coerce(morphology)
        self._sim: Simulation | None = None
        self._renderer = None
        self._ref = None

    # ------------------------------------------------------------------ helpers
    @property
    def simulation(self) -> Simulation:
        if self._sim is None:
            raise gym.error.ResetNeeded("call reset() before using the environment")
        return self._sim

    @property
    def model(self) -> mujoco.MjModel:
        """The current ``MjModel`` (after ``reset``; rebuilt by a reset with another morphology)."""
        return self.simulation.model

    @property
    def data(self) -> mujoco.MjData:
        """The current ``MjData`` (after ``reset``)."""
        return self.simulation.data

    @property
    def episode_steps(self) -> int:
        """Steps of a complete episode (settle, warm-up and measured cycles at 100 Hz) of this env's protocol."""
        return self._protocol_steps()

    def _protocol_steps(self) -> int:
        if self._sim is not None:
            return int(self._sim.plan.n_samples)
        return protocol_steps(self.constants, self.settings.cycle_period_s, self.settings.measured_cycles)

    def __getstate__(self) -> dict:
        # Rebuilt from the constructor's arguments and the current morphology (a Simulation holds MuJoCo
        # objects and views of them, and cannot be copied); the copy needs a reset.
        return {"init_kwargs": dict(self._init_kwargs, morphology=self.morphology)}

    def __setstate__(self, state: dict) -> None:
        self.__init__(**state["init_kwargs"])

    @property
    def dt(self) -> float:
        return self.constants.simulation.control_dt

    def _build(self) -> None:
        self._sim = Simulation(self.morphology, self.scenario, **self.settings.simulation_kwargs())
        m = self._sim.model
        if self.camera_name is not None and mujoco.mj_name2id(m, mujoco.mjtObj.mjOBJ_CAMERA, self.camera_name) < 0:
            names = [mujoco.mj_id2name(m, mujoco.mjtObj.mjOBJ_CAMERA, i) for i in range(m.ncam)]
            raise ValueError(f"camera_name {self.camera_name!r} is not a camera of the model; valid: {names}")
        if self.camera_id is not None and self.camera_id >= m.ncam:
            raise ValueError(f"camera_id {self.camera_id} is not a camera of the model; valid: -1 … {m.ncam - 1}")
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
        r = self._sim.robot
        m = self._sim.model
        self._walk, self._normal = r.walk_dir, r.ground_normal
        self._rot_t = r.slope_rotation.T.copy()  # world → slope frame
        self._qidx = np.stack([r.qpos_body_module, r.qpos_swing, r.qpos_lift, r.qpos_knee], axis=-1).ravel()
        self._vidx = r.qvel_joints.ravel()
        self._touch = np.ascontiguousarray(r.sensor_foot_touch, dtype=np.int64)
        self._units = selected_units(self.settings.torque_units)
        self._joint_torques = self.settings.torque_units in JOINT_READINGS
        # The slope-frame body position (the fitness reward's) and observations 0–58 are linear in
        # (qpos, qvel): one matrix, applied each step to the state the simulation recorded.
        nq, o = m.nq, N_POSITION
        A = np.zeros((N_POSITION + _N_LINEAR, nq + m.nv))
        A[0:3, 0:3] = self._rot_t
        A[o + 0, 0:3] = self._normal
        w0, x0, y0, z0 = r.torso_quat0 * np.array([1.0, -1.0, -1.0, -1.0])  # conj(q0) ⊗ q, as a matrix on q
        A[o + 1:o + 5, 3:7] = [[w0, -x0, -y0, -z0], [x0, w0, -z0, y0], [y0, z0, w0, -x0], [z0, -y0, x0, w0]]
        A[o + 5, nq:nq + 3] = self._walk
        A[o + 6, nq + 1] = 1.0
        A[o + 7, nq:nq + 3] = self._normal
        A[o + 8:o + 11, nq + 3:nq + 6] = np.eye(3)
        A[o + np.arange(11, 35), self._qidx] = 1.0
        A[o + np.arange(35, 59), nq + self._vidx] = 1.0
        from ._kernels import observe  # numba, imported with the first env rather than with the package

        self._observe = observe
        if A.shape[0] + len(self._touch) + 2 != N_POSITION + _N_OBS:  # observe writes exactly the buffer
            raise RuntimeError(f"the observation map has {A.shape[0] + len(self._touch) + 2} rows for a buffer of "
                               f"{N_POSITION + _N_OBS}")
        rows, cols = np.nonzero(A)  # the same map in CSR form, for the compiled observe kernel
        self._csr = (np.r_[0, np.cumsum(np.bincount(rows, minlength=A.shape[0]))].astype(np.int64),
                     cols.astype(np.int64), A[rows, cols].copy())
        self._state = np.zeros(nq + m.nv)  # the initial state, in the simulation's record layout
        # gait phase of the state after each period (k periods done; φ = 0 while settling)
        p, period = self._sim.plan, self.settings.cycle_period_s or self.constants.simulation.cycle_period_s
        phase = np.r_[0.0, np.maximum(p.time, 0.0) / period]
        self._phase_obs = np.stack([sin(2 * np.pi * phase), cos(2 * np.pi * phase)], axis=-1)

    def _reference(self):
        if self._ref is None:
            self._ref = reference_objectives(self.scenario, self.settings)
        return self._ref

    def _observation(self) -> np.ndarray:
        """The observation of the state after ``sim.periods_run`` periods (a view of ``_buf``, which starts with the
        slope-frame body position the fitness reward uses)."""
        sim = self._sim
        k = sim.periods_run
        if k:  # the state and sensors the simulation recorded at the end of period k − 1
            state, sensors = sim.state[k - 1], sim.period_sensors[k - 1]
        else:  # the initial state (after any reset noise)
            mujoco.mj_getState(sim.model, sim.data, self._state, sim.state_spec)
            state, sensors = self._state, sim.data.sensordata
        buf = self._buf = np.empty(N_POSITION + _N_OBS)
        ptr, idx, val = self._csr
        self._observe(ptr, idx, val, state, sensors, self._touch, self._phase_obs[k], buf)
        if self.observe_morphology:
            return np.concatenate([buf[N_POSITION:], self._morphology_obs])
        return buf[N_POSITION:]

    # ------------------------------------------------------------------ API
    def reset(self, *, seed: int | None = None, options: dict[str, Any] | None = None):
        super().reset(seed=seed)
        if options is not None and not isinstance(options, Mapping):
            raise TypeError(f"options must be a dict (e.g. {{'morphology': m}}) or None, got {type(options).__name__}")
        options = options or {}
        unknown = set(options) - {"morphology"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid: 'morphology'")
        new = None
        if "morphology" in options:  # an explicit body wins over the sampler (this reset only)
            new = Morphology.coerce(options["morphology"])
        elif self.morphology_sampler is not None:
            drawn = self.morphology_sampler(self.np_random)
            try:
                new = Morphology.coerce(drawn)
            except (TypeError, ValueError) as exc:
                raise ValueError(f"morphology_sampler returned an invalid morphology: {exc}") from None
        if new is not None:
            if new != self.morphology or self._sim is None:
                self.morphology = new
                self._sim = None
        if self._sim is None:
            self._build()
            if self.observe_morphology:
                from .bodies import normalised_morphology

                self._morphology_obs = normalised_morphology(self.morphology)
        else:
            self._sim.reset()
        sim = self._sim
        if self.reset_noise_scale > 0:  # as Ant-v5: uniform on the angles, normal on the speeds (docstring)
            d, scale = sim.data, self.reset_noise_scale
            d.qpos[self._qidx] += self.np_random.uniform(-scale, scale, 24)
            d.qvel[self._vidx] += scale * self.np_random.standard_normal(24)
            mujoco.mj_forward(sim.model, d)
        self._measure_start, self._n_samples = sim.plan.measure_start, sim.plan.n_samples
        self._return_so_far = 0.0
        self._x_prev = float(dot(sim.data.qpos[0:3], self._walk))
        if self.reward_mode == "fitness":
            from .running_fitness import RunningFitness

            ref = self._reference()
            p = sim.plan
            self._running = RunningFitness(self.settings.weight_map, ref, p.measure_stop - p.measure_start, self.dt,
                                           self.constants.motor.gear_ratio, self.settings.dexterity_penalty,
                                           self.settings.min_displacement,
                                           sim.robot.total_mass - self.scenario.payload_kg, self._units,
                                           self.settings.rotation_reference)
            # the commanded foot positions out of reach, per sample and leg (none under joint control)
            self._ik_failed = p.ik_failed.astype(bool) if self.control == "residual" else np.zeros_like(p.ik_failed,
                                                                                                          bool)
        return self._observation(), {"morphology": self.morphology.to_dict()}

    def step(self, action):
        ctrl, targets = self.step_targets(action)
        k = self.begin_step()
        self._sim.advance(ctrl, targets)
        return self.end_step(k)

    # The step in three parts, so that a vector env steps the physics of many envs in one call between them:
    # step_targets (checks only, changes nothing), begin_step, the simulation's period, end_step.
    def step_targets(self, action) -> tuple[np.ndarray | None, np.ndarray | None]:
        """The period's motor set-points and joint targets for ``action``, as ``Simulation.advance`` takes them
        (``None, None``: the built-in gait); the action and the episode are checked, nothing is changed."""
        sim = self._sim
        if sim is None:
            raise gym.error.ResetNeeded("call reset() before using the environment")
        if sim.done:
            raise gym.error.ResetNeeded("the episode has ended; call reset()")
        a = np.asarray(action)
        if a.shape != (24,) or a.dtype.kind not in "fiu":
            raise ValueError(f"action must be 24 real numbers (shape (24,); booleans and strings are not converted), "
                             f"got shape {a.shape} of {a.dtype}")
        if self.control == "residual" and not np.count_nonzero(a):
            return None, None  # the built-in gait exactly
        a = checked_action(a, self.action_space, self.control)
        targets = sim.planned_angles[sim.periods_run] + self.action_scale * a.reshape(6, 4) \
            if self.control == "residual" else a.reshape(6, 4)
        return joint_to_motor(targets, self.constants), targets

    def begin_step(self) -> int:
        """The step's bookkeeping before the physics (the fitness reward's window opens at its first period);
        the index of the period about to run, for :meth:`end_step`."""
        sim = self._sim
        k = sim.periods_run
        if k == self._measure_start and self.reward_mode == "fitness":
            self._running.start(float(dot(self._rot_t[0], sim.data.qpos[0:3])))
        return k

    def end_step(self, k: int):
        """The step after the physics of period ``k``: ``(observation, reward, terminated, truncated, info)``."""
        sim = self._sim
        obs = self._observation()
        terminated = sim.termination != ""
        truncated = (not terminated) and sim.periods_run >= self._n_samples
        info: dict[str, Any] = {}
        if self.reward_mode == "fitness":
            reward = self._fitness_step_reward(k, info)
        else:
            reward = self._dense_reward(k, obs[1:5].tolist(), terminated, info)
        if terminated or truncated:
            final = self._final_info(info)
            if self.reward_mode == "fitness":
                reward += self._whole_window_reward(self._return_so_far + reward, final)
                # the rewards and the fitness add the same terms in different orders: only rounding is left
                correction = -final["fitness"] - (self._return_so_far + reward)
                reward += correction
                info["reward_correction"] = correction
        self._return_so_far += reward
        if self.render_mode == "human":
            self.render()
        return obs, float(reward), terminated, truncated, info

    def _fitness_step_reward(self, k: int, info: dict) -> float:
        if k < self._measure_start:
            return 0.0
        sim = self._sim
        failed = self._ik_failed[k]
        forces = sim.drive_torques[k]
        if self.settings.dexterity_counts == "ik+saturation":  # objectives.dexterity_failures, one period
            sat = saturated(forces, sim.drive_speeds[k], sim.period_voltage_limits[k], self.constants)
            failed = failed | sat.reshape(6, 4).any(axis=1)
        if self._joint_torques:
            forces = joint_torque(forces, self.constants)
        return self._running.update(self._buf, forces, sim.last_period_power(), int(np.count_nonzero(failed)), info)

    def _whole_window_reward(self, return_so_far: float, info: dict) -> float:
        """What only the whole window decides, added to the last reward of the fitness reward: for a run that
        fell, diverged or made no progress, the penalty that replaces the running estimate
        (``info["reward_penalty"]``, the whole difference); for a completed one the vibration term, if weighted
        (an FFT of the window, ``info["reward_vibration"]``).  The running terms are not touched: they must
        reach their objectives on their own (the remaining ``reward_correction`` is rounding)."""
        obj = Objectives(**info["objectives"])
        if obj.fell or obj.diverged or obj.no_progress:  # scenario_fitness scores these the penalty
            info["reward_penalty"] = penalty = -info["fitness"] - return_so_far
            return penalty
        if not self.settings.weight_map.get("vibration"):
            return 0.0
        ref = Objectives(**info["reference_objectives"])
        info["reward_vibration"] = term = -normalised_terms(obj, ref, self.settings)["vibration"]
        return term

    def _dense_reward(self, k: int, q, terminated: bool, info: dict) -> float:
        sim = self._sim
        x = float(dot(sim.data.qpos[0:3], self._walk))
        dx, self._x_prev = x - self._x_prev, x
        v_cmd = sim.plan.commanded_speed
        power = sim.last_period_power()
        roll, pitch, _ = rpy_of(*q)
        w = self.dense_weights
        terms = {
            "forward": w["forward"] * dx / (v_cmd * self.dt) if v_cmd > 0 else 0.0,
            "energy": -w["energy"] * power / 100.0,
            "rotation": -w["rotation"] * (abs(roll) + abs(pitch)) / 0.1,
            "fall": -w["fall"] if terminated else 0.0,
        }
        info.update({f"reward_{n}": v for n, v in terms.items()})
        return sum(terms.values())

    def episode_trace(self):
        """The :class:`~hexapod_gym.trace.Trace` of the episode so far."""
        tr = self.simulation.trace()
        if self.control == "joint":
            tr.ik_failed = np.zeros_like(tr.ik_failed)
        return tr

    def _final_info(self, info: dict) -> dict:
        tr = self.episode_trace()
        try:
            res = score_trace(tr, self.scenario, self.settings)
        except ValueError as exc:  # the initial structure itself fails here: no normalisation
            if self.reward_mode == "fitness":
                raise
            res = ScenarioResult(trace_objectives(tr, self.settings), None, math.nan)
            info["fitness_error"] = str(exc)
        info["objectives"] = res.objectives.as_dict()
        info["fitness"] = res.fitness
        info["flags"] = res.flags
        info["morphology"] = self.morphology.to_dict()
        if res.reference is not None:
            info["reference_objectives"] = res.reference.as_dict()
        if self.trace_in_info:
            info["trace"] = tr
        return info

    def render(self):
        if self.render_mode is None:
            gym.logger.warn("render() called without a render_mode; pass render_mode='rgb_array' or 'human'")
            return None
        sim = self.simulation
        if self._renderer is None:
            from ..headless import headless, use_headless_gl

            if self.render_mode == "human" and headless():
                raise RuntimeError("render_mode='human' needs a display (DISPLAY is not set); on a headless "
                                   "machine use render_mode='rgb_array'")
            use_headless_gl()
            from gymnasium.envs.mujoco.mujoco_rendering import MujocoRenderer

            camera = dict(camera_id=self.camera_id) if self.camera_id is not None else dict(
                camera_name=self.camera_name or "track")
            self._renderer = MujocoRenderer(sim.model, sim.data, width=self.width, height=self.height, **camera)
        return self._renderer.render(self.render_mode)

    def close(self):
        if self._renderer is not None:
            self._renderer.close()
            self._renderer = None
