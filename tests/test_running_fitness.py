"""The env's running fitness (``envs/running_fitness.py`` and its compiled kernel ``envs/_kernels.py``) against
the one definition of the objectives, ``hexapod_gym.objectives`` with the normalisation of ``fitness.py``.

The kernel is a second, incremental form of six objectives (energy, rotation, torque, dexterity, mass,
translation), kept for speed.  These tests are what ties the two forms: on random windows fed to the kernel
directly, and on random episodes of the env (settings, scenario, morphology, control), every running term must
reach its batch objective to rounding, and the last step's ``reward_correction`` must stay rounding — so a
drift of either form fails here instead of being absorbed by the correction.
"""

from __future__ import annotations

from dataclasses import replace
from types import SimpleNamespace

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import example, given, settings, strategies as st

from hexapod_gym.envs.running_fitness import RunningFitness
from hexapod_gym.fitness import EvaluationSettings, normalised_terms
from hexapod_gym.morphology import PARAMETERS, Morphology
from hexapod_gym.objectives import (
    DEXTERITY_COUNTS,
    OBJECTIVE_NAMES,
    TORQUE_READINGS,
    Objectives,
    dexterity,
    energy_per_metre,
    objectives_from_trace,
    rotational_motion,
    selected_units,
    torque_differences,
    translational_motion,
)
from hexapod_gym.scenario import Scenario
from hexapod_gym.trace import quat_to_rpy

RUNNING = ("energy", "rotation", "torque", "dexterity", "mass", "translation")  # the kernel's terms
GEAR = 100.0
DT = 0.01

# ------------------------------------------------------------------ the kernel on synthetic windows


def _window(seed: int, n: int, substeps: int, speed: float, noise: float):
    """A random but plausible measured window: slope-frame positions, orientations near the nominal one, motor
    torques (``substeps`` physics steps per sample), battery power and IK failures per sample."""
    rng = np.random.default_rng(seed)
    t = DT * np.arange(1, n + 1)
    x0 = rng.uniform(-0.05, 0.05)
    pos = np.c_[x0 + speed * t + noise * rng.standard_normal(n), 0.01 + noise * rng.standard_normal(n),
                0.1 + noise * rng.standard_normal(n)]
    tilt = rng.uniform(-0.05, 0.05, 3)
    half = 0.5 * (tilt + 10 * noise * rng.standard_normal((n, 3)))  # small rotations about x, y, z
    q = np.c_[np.ones(n), half]
    q /= np.linalg.norm(q, axis=1, keepdims=True)
    forces = rng.normal(0.0, rng.uniform(0.01, 0.1, 24), (n, substeps, 24))
    power = rng.uniform(0.0, 60.0, n)
    failed = rng.random((n, 6)) < rng.uniform(0.0, 0.5)
    return dict(x0=x0, t=t, pos=pos, q=q, forces=forces, power=power, failed=failed)


def _batch_terms(w, m: int, s: EvaluationSettings, ref, robot_mass: float) -> dict:
    """Eq. 11's terms of the first ``m`` samples, from the objective functions and ``normalised_terms``."""
    sl = slice(0, m)
    rms = GEAR * np.sqrt(np.mean(w["forces"][sl] ** 2, axis=(0, 1)))
    values = dict(
        energy=energy_per_metre(w["power"][sl], DT, w["pos"][m - 1, 0] - w["x0"], s.min_displacement),
        rotation=rotational_motion(quat_to_rpy(w["q"][sl]), s.rotation_reference),
        torque=torque_differences(rms[selected_units(s.torque_units)]),
        dexterity=dexterity(w["failed"][sl], s.dexterity_penalty),
        mass=robot_mass,
        translation=translational_motion(w["t"][sl], w["pos"][sl]))
    obj = Objectives(**{f: values.get(f, 0.0) for f in Objectives.__dataclass_fields__})
    return normalised_terms(obj, ref, s)


def _run_kernel(w, s: EvaluationSettings, ref, robot_mass: float, gains_scale=None):
    n = len(w["t"])
    rf = RunningFitness(s.weight_map, ref, n, DT, GEAR, s.dexterity_penalty, s.min_displacement, robot_mass,
                        selected_units(s.torque_units), s.rotation_reference)
    if gains_scale is not None:  # a deliberately drifted kernel, to show that the comparison sees it
        rf.params[gains_scale[0]] *= gains_scale[1]
    rf.start(w["x0"])
    buf = np.zeros(3 + 67)
    returns, shares = [], []
    for k in range(n):
        buf[0:3] = w["pos"][k]
        buf[4:8] = w["q"][k]
        info = {}
        returns.append(rf.update(buf, w["forces"][k], w["power"][k], int(w["failed"][k].sum()), info))
        shares.append(info)
    return np.array(returns), shares


# at least one weighted objective: a fitness of nothing is refused (EvaluationSettings)
_weights = st.fixed_dictionaries({}, optional={o: st.sampled_from([0.5, 1.0, 2.5]) for o in RUNNING}).filter(bool)
# the kernel sees the torques it is handed; which torques those are (units or joints) is the env's part, checked on
# env episodes below
_settings = st.builds(EvaluationSettings, weights=_weights, torque_units=st.sampled_from(["differential", "leg"]),
                      rotation_reference=st.sampled_from(["mean", "nominal"]),
                      dexterity_penalty=st.sampled_from([10.0, 3.0]), min_displacement=st.sampled_from([1e-3, 0.05]))
_REF = SimpleNamespace(energy=250.0, rotation=0.4, torque=0.05, mass=4.2, translation=0.002)  # any positive scale


@settings(max_examples=60, derandomize=True)
@given(s=_settings, seed=st.integers(0, 2**32 - 1), n=st.integers(2, 40), substeps=st.integers(1, 5),
       speed=st.sampled_from([0.06, 0.0, -0.02]), noise=st.sampled_from([1e-4, 1e-3, 1e-2]))
def test_kernel_after_m_samples_is_m_over_n_times_the_batch_objectives_of_those_samples(s, seed, n, substeps, speed,
                                                                                          noise):
    """After m of the window's N samples, minus the rewards so far is (m/N)·Σ of the batch objectives' Eq. 11
    terms on those m samples, and each term's running share is its own term: at every m, to rounding."""
    w = _window(seed, n, substeps, speed, noise)
    ref = replace(Objectives(**{f: 1.0 for f in Objectives.__dataclass_fields__}), **vars(_REF))
    rewards, shares = _run_kernel(w, s, ref, 4.5)
    share_so_far = {o: 0.0 for o in RUNNING}
    for m in range(1, n + 1):
        for o in RUNNING:
            share_so_far[o] -= shares[m - 1].get(f"reward_{o}", 0.0)
        if m < 2:
            continue  # a single sample has no translation line
        terms = _batch_terms(w, m, s, ref, 4.5)
        assert -rewards[:m].sum() == pytest.approx(m / n * sum(terms.values()), rel=1e-9, abs=1e-12), m
        for o, v in terms.items():
            assert share_so_far[o] == pytest.approx(m / n * v, rel=1e-9, abs=1e-12), (m, o)


def test_the_kernel_comparison_fails_when_one_form_drifts():
    """The comparison above is sharp: a kernel whose energy gain is off by one part in a million fails it."""
    from hexapod_gym.envs import _kernels as K

    s = EvaluationSettings(weights=dict(energy=1.0, rotation=1.0))
    w = _window(0, 30, 2, 0.06, 1e-3)
    ref = replace(Objectives(**{f: 1.0 for f in Objectives.__dataclass_fields__}), **vars(_REF))
    rewards, _ = _run_kernel(w, s, ref, 4.5, gains_scale=(K.P_K_ENERGY, 1 + 1e-6))
    assert -rewards.sum() != pytest.approx(sum(_batch_terms(w, 30, s, ref, 4.5).values()), rel=1e-9)


# ------------------------------------------------------------------ the env on random episodes

_LO = np.array([p.lower for p in PARAMETERS])
_HI = np.array([p.upper for p in PARAMETERS])
#: scenarios the initial structure walks (the normalisation needs it), every gait among them
SCENARIOS = (Scenario(), Scenario(slope_deg=30), Scenario(slope_deg=-30, payload_kg=1.0),
             Scenario(slope_deg=15, gait="tripod"), Scenario(friction=0.8, gait="wave"))
_ALL_SIX = dict(energy=1.0, rotation=1.0, torque=1.0, dexterity=1.0, mass=1.0, translation=1.0)


def _episode(scenario, s: EvaluationSettings, morphology, control: str, noise: float):
    env = gym.make("Szabadka3-v0", slope_deg=scenario.slope_deg, payload_kg=scenario.payload_kg,
                   friction=scenario.friction, gait=scenario.gait, settings=s, control=control,
                   reset_noise_scale=noise, trace_in_info=False, max_episode_steps=-1)
    env.reset(seed=0, options={"morphology": morphology})
    sim = env.unwrapped.simulation
    total, shares, done = 0.0, {}, False
    while not done:
        if control == "joint":  # the built-in gait's targets, a little off: a policy of its own
            action = (sim.planned_angles[sim.periods_run].ravel() + 0.02).astype(np.float32)
        else:
            action = np.zeros(24, np.float32)
        _, r, term, trunc, info = env.step(action)
        total += r
        done = term or trunc
        for key, v in info.items():
            if key.startswith("reward_"):
                shares[key] = shares.get(key, 0.0) + v
    env.close()
    return total, shares, info


@settings(max_examples=6, derandomize=True)
@given(scenario=st.sampled_from(SCENARIOS),
       s=st.builds(EvaluationSettings, measured_cycles=st.just(1), cycle_period_s=st.sampled_from([None, 0.9]),
                   driver=st.sampled_from(["linear", "pwm"]), torque_units=st.sampled_from(sorted(TORQUE_READINGS)),
                   dexterity_counts=st.sampled_from(DEXTERITY_COUNTS),
                   vibration_kind=st.sampled_from(["peak", "rms"]),
                   rotation_reference=st.sampled_from(["mean", "nominal"]),
                   weights=st.dictionaries(st.sampled_from(OBJECTIVE_NAMES), st.sampled_from([0.5, 1.0, 2.0]),
                                           min_size=1)),
       u=st.none() | st.lists(st.floats(0.0, 1.0), min_size=19, max_size=19),
       control=st.sampled_from(["residual", "joint"]), noise=st.sampled_from([0.0, 0.03]))
@example(scenario=Scenario(slope_deg=-30), s=EvaluationSettings(measured_cycles=1, weights=_ALL_SIX), u="ik-failures",
         control="residual", noise=0.0)
@example(scenario=Scenario(slope_deg=30), s=EvaluationSettings(measured_cycles=1, weights=_ALL_SIX), u="saturation",
         control="residual", noise=0.0)
def test_each_running_term_reaches_its_objective_and_the_last_correction_is_rounding(scenario, s, u, control, noise):
    """On an env episode with any settings (weights, vibration kind, torque units, rotation reference, driver,
    cycle period), scenario, morphology and control: the sum of each ``reward_<objective>`` is minus that
    objective's Eq. 11 term of the final ``info`` (``normalised_terms`` of the batch objectives), and
    ``|reward_correction| ≤ 1e-9·fitness``."""
    if u == "ik-failures":  # outer feet out of reach over part of the stride: the dexterity term is not 0
        morphology = Morphology(outer_trajectory_y_offset=0.255)
    elif u == "saturation":  # a 90 mm step uphill: the drives reach their voltage limit, the dexterity term is not 0
        morphology = Morphology(trajectory_height=0.09)
    else:
        morphology = Morphology() if u is None else Morphology.from_vector(_LO + np.array(u) * (_HI - _LO))
    total, shares, info = _episode(scenario, s, morphology, control, noise)
    fitness = info["fitness"]
    assert abs(info["reward_correction"]) <= 1e-9 * abs(fitness)
    assert total == pytest.approx(-fitness, rel=1e-12)
    obj, ref = Objectives(**info["objectives"]), Objectives(**info["reference_objectives"])
    if obj.fell or obj.diverged or obj.no_progress:  # the penalty replaces the estimate, and says so
        assert "reward_penalty" in shares
        return
    terms = normalised_terms(obj, ref, s)
    for name, term in terms.items():
        assert -shares[f"reward_{name}"] == pytest.approx(term, rel=1e-9, abs=1e-12), name
    assert set(k[len("reward_"):] for k in shares) - {"correction"} == set(terms)
    if u in ("ik-failures", "saturation"):
        assert terms["dexterity"] > 0


def test_running_fitness_is_the_fitness_of_the_window_so_far_on_a_trace():
    """After m of the window's N samples, minus the rewards so far is (m/N)·(Eq. 11 sum of the window so far's
    objectives), each computed by hexapod_gym.objectives on the env's trace cut at m."""
    weights = _ALL_SIX
    env = gym.make("Szabadka3-Downhill30-v0", measured_cycles=1, weights=weights)
    env.reset(seed=0, options={"morphology": Morphology(outer_trajectory_y_offset=0.255)})
    sim, returns, done = env.unwrapped.simulation, [], False
    while not done:
        _, r, term, trunc, info = env.step(np.zeros(24, np.float32))
        returns.append(r)
        done = term or trunc
    tr, ref = env.unwrapped.episode_trace(), Objectives(**info["reference_objectives"])
    start, n = tr.measure_start, tr.measure_stop - tr.measure_start
    so_far = -np.cumsum(returns)
    s = env.unwrapped.settings
    for m in (2, 3, n // 3, n // 2, n - 1):
        obj = objectives_from_trace(replace(tr, measure_stop=start + m))
        e_m = sum(normalised_terms(obj, ref, s).values())
        assert so_far[start + m - 1] == pytest.approx(m / n * e_m, rel=1e-9), m
    assert sim.plan.ik_failed[tr.window].any()  # the dexterity term is exercised


def test_a_failed_run_gets_its_penalty_as_a_named_term_not_as_a_correction():
    """A design that does not walk (3 mm stride uphill): the last step brings ``reward_penalty``, the return is
    minus the penalty, and ``reward_correction`` stays rounding."""
    env = gym.make("Szabadka3-Uphill30-v0", measured_cycles=1, trace_in_info=False)
    env.reset(seed=0, options={"morphology": Morphology(trajectory_length=0.003)})
    total, done = 0.0, False
    while not done:
        _, r, term, trunc, info = env.step(np.zeros(24, np.float32))
        total += r
        done = term or trunc
    assert "no_progress" in info["flags"] and info["fitness"] >= 10.0
    assert info["reward_penalty"] != 0 and abs(info["reward_correction"]) <= 1e-9 * info["fitness"]
    assert total == pytest.approx(-info["fitness"], rel=1e-12)
