"""Running estimate of a scenario's fitness over the measured window so far: the envs' per-step reward.

After ``m`` of the window's ``N`` samples, ``F_m = (m/N)·e_m``, with ``e_m`` the fitness (Eq. 11/12) of the
window so far computed from running sums: energy ``E_m/Δx_m`` (Δx floored as in f_E), the RMS of roll,
pitch and yaw about their running means, the spread of the selected units' running RMS torques, the IK
failures so far, the mass and, when weighted, the translational errors.  The reward of step ``m`` is
``−(F_m − F_{m−1})``, so the rewards add up to ``−F_N``; the environment replaces the last estimate by the
exact fitness (``fitness.scenario_fitness`` on the trace), so the episode return is exactly −fitness.
The vibration term (an FFT of the whole window) and a fall's penalty arrive with that last step.

These sums mirror the pure objective functions of ``hexapod_gym.objectives``, which stay the definition;
here they only shape the reward (``tests/test_env.py`` checks the final estimate against them).
"""

from __future__ import annotations

import math

import numpy as np

__all__ = ["RunningFitness"]


class RunningFitness:
    def __init__(self, weights: dict, ref, n_window: int, dt: float, gear: float, dexterity_penalty: float,
                 min_displacement: float, robot_mass: float):
        self.w = weights
        self.ref = ref
        self.n = n_window
        self.dt = dt
        self.gear2 = gear * gear
        self.penalty = dexterity_penalty
        self.floor = min_displacement
        self.mass_term = weights.get("mass", 0.0) * robot_mass / ref.mass
        self.m = 0
        self.energy = 0.0
        self.x0 = None
        self.rot1 = [0.0, 0.0, 0.0]
        self.rot2 = [0.0, 0.0, 0.0]
        self.tq = None
        self.fails = 0
        self.tr = [0.0] * 9  # Σt, Σt², Σx, Σx², Σtx, Σ(y−y0)², Σz, Σz², y0
        self.previous = 0.0
        self.terms_previous: dict[str, float] = {}

    def start(self, x_before: float) -> None:
        """The position along the slope just before the window's first sample (Δx counts from it)."""
        self.x0 = float(x_before)

    def update(self, power: float, position, rpy, torque_mean_square, n_failed: int) -> tuple[float, dict]:
        """Add one sample of the window; return (reward, per-term rewards)."""
        m = self.m = self.m + 1
        x = float(position[0])
        self.energy += power * self.dt
        for i in range(3):
            self.rot1[i] += rpy[i]
            self.rot2[i] += rpy[i] * rpy[i]
        tq = torque_mean_square
        self.tq = tq.copy() if self.tq is None else self.tq + tq
        self.fails += n_failed
        w, ref = self.w, self.ref
        terms = {}
        if w.get("energy"):
            terms["energy"] = w["energy"] * self.energy / max(x - self.x0, self.floor) / ref.energy
        if w.get("rotation"):
            var = max(self.rot2[i] / m - (self.rot1[i] / m) ** 2 for i in range(3))
            terms["rotation"] = w["rotation"] * math.degrees(math.sqrt(max(var, 0.0))) / ref.rotation
        if w.get("torque"):
            rms = np.sqrt(self.tq * (self.gear2 / m))
            mean = float(rms.mean())
            terms["torque"] = w["torque"] * math.sqrt(max(float(np.dot(rms, rms)) / len(rms) - mean * mean, 0.0)) / ref.torque
        if w.get("dexterity"):
            terms["dexterity"] = w["dexterity"] * self.penalty * self.fails / (6 * m)
        if w.get("mass"):
            terms["mass"] = self.mass_term
        if w.get("translation"):
            terms["translation"] = w["translation"] * self._translation(m, position) / ref.translation
        scale = m / self.n
        per_term = {}
        for name, value in terms.items():
            now = scale * value
            per_term[name] = -(now - self.terms_previous.get(name, 0.0))
            self.terms_previous[name] = now
        total = scale * sum(terms.values())
        reward, self.previous = -(total - self.previous), total
        return reward, per_term

    def _translation(self, m: int, p) -> float:
        t = m * self.dt
        s = self.tr
        if m == 1:
            s[8] = float(p[1])
        s[0] += t
        s[1] += t * t
        s[2] += p[0]
        s[3] += p[0] * p[0]
        s[4] += t * p[0]
        s[5] += (p[1] - s[8]) ** 2
        s[6] += p[2]
        s[7] += p[2] * p[2]
        if m < 2:
            return 0.0
        stt = s[1] - s[0] ** 2 / m
        sxx = s[3] - s[2] ** 2 / m
        stx = s[4] - s[0] * s[2] / m
        ex = max(sxx - (stx * stx / stt if stt > 0 else 0.0), 0.0) / m
        ey = s[5] / m
        ez = max(s[7] / m - (s[6] / m) ** 2, 0.0)
        return math.sqrt(max(ex, ey, ez))
