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
    _TERMS = ("energy", "rotation", "torque", "dexterity", "mass", "translation")

    def __init__(self, weights: dict, ref, n_window: int, dt: float, gear: float, dexterity_penalty: float,
                 min_displacement: float, robot_mass: float, units):
        w = weights
        self.n = n_window
        self.dt = dt
        self.floor = min_displacement
        self.units = np.asarray(units)
        self.gear2 = gear * gear
        # each term's weight over its normalisation (Eq. 11/12)
        self.k_energy = w.get("energy", 0.0) / ref.energy
        self.k_rotation = w.get("rotation", 0.0) / ref.rotation
        self.k_torque = w.get("torque", 0.0) / ref.torque
        self.k_dexterity = w.get("dexterity", 0.0) * dexterity_penalty / 6.0
        self.mass_term = w.get("mass", 0.0) * robot_mass / ref.mass
        self.k_translation = w.get("translation", 0.0) / ref.translation if w.get("translation") else 0.0
        gains = (self.k_energy, self.k_rotation, self.k_torque, self.k_dexterity, self.mass_term, self.k_translation)
        #: the weighted terms, in order, with their ``info`` keys
        self.active = tuple((i, "reward_" + name) for i, (name, g) in enumerate(zip(self._TERMS, gains)) if g)
        self.m = 0
        self.energy = 0.0
        self.x0 = 0.0
        self.r1 = [0.0, 0.0, 0.0]
        self.r2 = [0.0, 0.0, 0.0]
        self.sq = np.zeros(24)  # Σ over the window's physics steps of each motor torque² [N²·m²]
        self._sq_step = np.zeros(24)
        self._root = np.zeros(24)
        self._unit_mask = np.zeros(24)
        self._unit_mask[self.units] = 1.0  # the units the torque objective spreads over
        self._n_units = len(self.units)
        self.n_steps = 0
        self.fails = 0
        self.tr = [0.0] * 9  # Σt, Σt², Σx, Σx², Σtx, Σ(y−y0)², Σz, Σz², y0
        self.previous = 0.0
        self.now = [0.0] * len(self._TERMS)  # each term's share of the estimate F_m
        self._next = [0.0] * len(self._TERMS)

    def start(self, x_before: float) -> None:
        """The position along the slope just before the window's first sample (Δx counts from it)."""
        self.x0 = float(x_before)

    def update(self, power: float, position, roll: float, pitch: float, yaw: float, forces, n_failed: int,
               info: dict | None = None) -> float:
        """Add one sample of the window — battery power [W], slope-frame position, relative roll/pitch/yaw
        [rad], the period's motor torques (substeps × 24) [N·m], IK failures — and return the reward; each
        objective's share of it goes to ``info["reward_<objective>"]``."""
        m = self.m = self.m + 1
        self.energy += power * self.dt
        r1, r2 = self.r1, self.r2
        r1[0] += roll
        r1[1] += pitch
        r1[2] += yaw
        r2[0] += roll * roll
        r2[1] += pitch * pitch
        r2[2] += yaw * yaw
        self.sq += np.einsum("ij,ij->j", forces, forces, out=self._sq_step)
        self.n_steps += len(forces)
        self.fails += n_failed
        scale = m / self.n
        v = self._next  # each term's share of F_m (inactive terms stay 0)
        if self.k_energy:
            v[0] = self.k_energy * self.energy / max(float(position[0]) - self.x0, self.floor) * scale
        if self.k_rotation:
            var = max(r2[0] / m - (r1[0] / m) ** 2, r2[1] / m - (r1[1] / m) ** 2, r2[2] / m - (r1[2] / m) ** 2)
            v[1] = self.k_rotation * math.degrees(math.sqrt(max(var, 0.0))) * scale
        if self.k_torque:  # spread of the units' RMS output torques N·sqrt(Σ τ²/n)
            c = self.gear2 / self.n_steps
            root = np.sqrt(self.sq, out=self._root)
            mean = math.sqrt(c) * float(root @ self._unit_mask) / self._n_units
            mean_square = c * float(self.sq @ self._unit_mask) / self._n_units
            v[2] = self.k_torque * math.sqrt(max(mean_square - mean * mean, 0.0)) * scale
        if self.k_dexterity:
            v[3] = self.k_dexterity * self.fails / m * scale
        v[4] = self.mass_term * scale
        if self.k_translation:
            v[5] = self.k_translation * self._translation(m, position) * scale
        now = self.now
        if info is not None:
            for i, key in self.active:
                info[key] = now[i] - v[i]
        self.now, self._next = v, now
        total = v[0] + v[1] + v[2] + v[3] + v[4] + v[5]
        reward, self.previous = self.previous - total, total
        return reward

    def _translation(self, m: int, p) -> float:
        t = m * self.dt
        s = self.tr
        if m == 1:
            s[8] = float(p[1])
        x, y, z = float(p[0]), float(p[1]), float(p[2])
        s[0] += t
        s[1] += t * t
        s[2] += x
        s[3] += x * x
        s[4] += t * x
        s[5] += (y - s[8]) ** 2
        s[6] += z
        s[7] += z * z
        if m < 2:
            return 0.0
        stt = s[1] - s[0] ** 2 / m
        sxx = s[3] - s[2] ** 2 / m
        stx = s[4] - s[0] * s[2] / m
        ex = max(sxx - (stx * stx / stt if stt > 0 else 0.0), 0.0) / m
        ey = s[5] / m
        ez = max(s[7] / m - (s[6] / m) ** 2, 0.0)
        return math.sqrt(max(ex, ey, ez))
