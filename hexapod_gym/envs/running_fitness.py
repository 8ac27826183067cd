"""Running estimate of a scenario's fitness over the measured window so far: the envs' per-step reward.

After ``m`` of the window's ``N`` samples, ``F_m = (m/N)·e_m``, with ``e_m`` the fitness (Eq. 11/12) of the
window so far computed from running sums: energy ``E_m/Δx_m`` (Δx floored as in f_E), the RMS of roll, pitch
and yaw about their running means (or about the nominal orientation, ``EvaluationSettings.rotation_reference``), the
spread of the selected units' running RMS torques, the IK failures so far, the mass and, when weighted, the
translational errors.  The reward of step ``m`` is ``−(F_m − F_{m−1})``, so the rewards add up to ``−F_N``,
the running terms of the exact fitness (``fitness.scenario_fitness`` on the trace).  The vibration term (an
FFT of the whole window) and a failed run's penalty arrive with the last step; what is left between the
return and −fitness is rounding.

These sums are a second, compiled form of the objective functions of ``hexapod_gym.objectives``, which stay
the definition (the compiled form is what keeps an env step fast): ``tests/test_running_fitness.py``
compares the two, term by term, over random settings, windows and episodes.
"""

from __future__ import annotations

import numpy as np

from . import _kernels as K

__all__ = ["RunningFitness"]


class RunningFitness:
    """The running sums of one episode's measured window; :meth:`update` is one compiled call per step."""

    _TERMS = ("energy", "rotation", "torque", "dexterity", "mass", "translation")

    def __init__(self, weights: dict, ref, n_window: int, dt: float, gear: float, dexterity_penalty: float,
                 min_displacement: float, robot_mass: float, units, rotation_reference: str = "mean"):
        w = weights
        units = np.asarray(units)
        # each term's weight over its normalisation (Eq. 11/12)
        gains = (w.get("energy", 0.0) / ref.energy, w.get("rotation", 0.0) / ref.rotation,
                 w.get("torque", 0.0) / ref.torque, w.get("dexterity", 0.0) * dexterity_penalty / 6.0,
                 w.get("mass", 0.0) * robot_mass / ref.mass,
                 w.get("translation", 0.0) / ref.translation if w.get("translation") else 0.0)
        #: the weighted terms, in order, with their ``info`` keys
        self.active = tuple((i, "reward_" + name) for i, (name, g) in enumerate(zip(self._TERMS, gains)) if g)
        p = np.zeros(K.P_SIZE)
        p[K.P_N], p[K.P_DT], p[K.P_FLOOR], p[K.P_GEAR2] = n_window, dt, min_displacement, gear * gear
        (p[K.P_K_ENERGY], p[K.P_K_ROTATION], p[K.P_K_TORQUE], p[K.P_K_DEXTERITY], p[K.P_MASS_TERM],
         p[K.P_K_TRANSLATION]) = gains
        p[K.P_N_UNITS] = len(units)
        p[K.P_ROT_NOMINAL] = 1.0 if rotation_reference == "nominal" else 0.0
        self.params = p
        self.state = np.zeros(K.S_SIZE)  # see _kernels: counts and running sums
        self.sq = np.zeros(24)  # Σ over the window's physics steps of each motor torque² [N²·m²]
        self.unit_mask = np.zeros(24)
        self.unit_mask[units] = 1.0  # the units the torque objective spreads over
        self.now = np.zeros(len(self._TERMS))  # each term's share of the estimate F_m
        self.delta = np.zeros(len(self._TERMS))  # and of the last reward

    def start(self, x_before: float) -> None:
        """The position along the slope just before the window's first sample (Δx counts from it)."""
        self.state[K.S_X0] = float(x_before)

    def update(self, buf: np.ndarray, forces: np.ndarray, power: float, n_failed: int,
               info: dict | None = None) -> float:
        """Add one sample of the window and return its reward; each objective's share goes to
        ``info["reward_<objective>"]``.

        ``buf``: the env's observe buffer (slope-frame body position [m], then the observation, whose
        1–4 are the orientation relative to the nominal one); ``forces``: the period's motor torques
        (substeps × 24) [N·m] (the joint torques under a joint reading); ``power``: its mean battery power [W];
        ``n_failed``: the legs whose commanded foot position failed in this sample (``objectives.dexterity_failures``).
        """
        reward = K.fitness_update(self.state, self.params, self.sq, self.unit_mask, self.now, self.delta, buf,
                                  forces, power, n_failed)
        if info is not None:
            d = self.delta
            for i, key in self.active:
                info[key] = float(d[i])
        return reward
