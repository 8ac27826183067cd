"""The envs' per-step arithmetic, compiled with numba: the observation and the running fitness.

Each env step between two MuJoCo calls used to be some twenty small numpy calls (matrix products,
slices, reductions of a 10 × 24 block); each costs a microsecond or two once MuJoCo's step has pushed
numpy's code out of the caches.  These two kernels do the same arithmetic in one call each.  They are
compiled on first use and cached on disk (``cache=True``); the layout of every array is fixed by the
callers (``szabadka.py``, ``running_fitness.py``), which document it.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit as _njit

from .szabadka import N_POSITION  # the observe buffer's layout


def njit(cache: bool = True):
    """``numba.njit``, cached on disk; without a writable cache directory (a read-only install and no
    ``NUMBA_CACHE_DIR``: numba refuses to decorate, numba#5566) compiled in each process instead."""
    def wrap(fn):
        try:
            return _njit(cache=cache)(fn)
        except RuntimeError:  # "cannot cache function ...: no locator available"
            return _njit(cache=False)(fn)
    return wrap

# running-fitness state ``s`` (float64): sample count, energy, x before the window, Σ(roll, pitch, yaw),
# Σ(roll², pitch², yaw²), physics steps, IK failures, the previous estimate F_{m−1}, the translation sums
S_M, S_ENERGY, S_X0, S_R1, S_R2, S_STEPS, S_FAILS, S_PREVIOUS, S_TR = 0, 1, 2, 3, 6, 9, 10, 11, 12
S_SIZE = S_TR + 9  # Σt, Σt², Σx, Σx², Σtx, Σ(y−y0)², Σz, Σz², y0
# parameters ``p`` (float64)
(P_N, P_DT, P_FLOOR, P_GEAR2, P_K_ENERGY, P_K_ROTATION, P_K_TORQUE, P_K_DEXTERITY, P_MASS_TERM, P_K_TRANSLATION,
 P_N_UNITS, P_ROT_NOMINAL) = range(12)
P_SIZE = 12  # P_ROT_NOMINAL: 1 if f_r is taken about the nominal orientation, 0 about the window's mean


@njit(cache=True)
def observe(indptr, indices, values, state, sensors, touch, phase, out):  # pragma: no cover (compiled)
    """``out[:r] = M·state`` (M in CSR form, r rows: position, then observations 0–58), then the foot
    contacts ``sensors[touch] > 0`` and the two phase values."""
    rows = indptr.shape[0] - 1
    for r in range(rows):
        acc = 0.0
        for j in range(indptr[r], indptr[r + 1]):
            acc += values[j] * state[indices[j]]
        out[r] = acc
    for i in range(touch.shape[0]):
        out[rows + i] = 1.0 if sensors[touch[i]] > 0.0 else 0.0
    out[rows + touch.shape[0]] = phase[0]
    out[rows + touch.shape[0] + 1] = phase[1]


@njit(cache=True)
def _translation(s, m, t, x, y, z):  # pragma: no cover (compiled)
    tr = S_TR
    if m == 1:
        s[tr + 8] = y
    s[tr + 0] += t
    s[tr + 1] += t * t
    s[tr + 2] += x
    s[tr + 3] += x * x
    s[tr + 4] += t * x
    s[tr + 5] += (y - s[tr + 8]) ** 2
    s[tr + 6] += z
    s[tr + 7] += z * z
    if m < 2:
        return 0.0
    stt = s[tr + 1] - s[tr + 0] ** 2 / m
    sxx = s[tr + 3] - s[tr + 2] ** 2 / m
    stx = s[tr + 4] - s[tr + 0] * s[tr + 2] / m
    ex = max(sxx - (stx * stx / stt if stt > 0 else 0.0), 0.0) / m
    ey = s[tr + 5] / m
    ez = max(s[tr + 7] / m - (s[tr + 6] / m) ** 2, 0.0)
    return math.sqrt(max(ex, max(ey, ez)))


@njit(cache=True)
def fitness_update(s, p, sq, mask, now, delta, buf, forces, power, n_failed):  # pragma: no cover
    """Add one sample to the running fitness and return its reward ``F_{m−1} − F_m``.

    ``buf``: the observe buffer (slope-frame position, then the observation, whose 1–4 are the orientation
    relative to the nominal one); ``forces``: the period's motor torques (substeps × 24) [N·m]; ``power``:
    its mean battery power [W].  Each term's new share of ``F_m`` goes to ``now`` and its reward share to
    ``delta``.
    """
    px, py, pz = buf[0], buf[1], buf[2]
    w, x, y, z = buf[N_POSITION + 1], buf[N_POSITION + 2], buf[N_POSITION + 3], buf[N_POSITION + 4]
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    yaw = math.atan2(2 * (w * z + x * y), 1 - 2 * (y * y + z * z))
    m = s[S_M] + 1.0
    s[S_M] = m
    s[S_ENERGY] += power * p[P_DT]
    s[S_R1] += roll
    s[S_R1 + 1] += pitch
    s[S_R1 + 2] += yaw
    s[S_R2] += roll * roll
    s[S_R2 + 1] += pitch * pitch
    s[S_R2 + 2] += yaw * yaw
    for c in range(forces.shape[1]):
        acc = 0.0
        for r in range(forces.shape[0]):
            acc += forces[r, c] * forces[r, c]
        sq[c] += acc
    s[S_STEPS] += forces.shape[0]
    s[S_FAILS] += n_failed

    scale = m / p[P_N]
    v = np.zeros(6)
    if p[P_K_ENERGY] != 0.0:
        v[0] = p[P_K_ENERGY] * s[S_ENERGY] / max(px - s[S_X0], p[P_FLOOR]) * scale
    if p[P_K_ROTATION] != 0.0:
        about = 1.0 - p[P_ROT_NOMINAL]  # the mean square about the running mean, or about zero
        var = s[S_R2] / m - about * (s[S_R1] / m) ** 2
        for a in range(1, 3):
            var = max(var, s[S_R2 + a] / m - about * (s[S_R1 + a] / m) ** 2)
        v[1] = p[P_K_ROTATION] * math.degrees(math.sqrt(max(var, 0.0))) * scale
    if p[P_K_TORQUE] != 0.0:  # spread of the units' RMS output torques N·sqrt(Σ τ²/n)
        c = p[P_GEAR2] / s[S_STEPS]
        root, total_sq = 0.0, 0.0
        for u in range(sq.shape[0]):
            if mask[u] != 0.0:
                root += math.sqrt(sq[u])
                total_sq += sq[u]
        mean = math.sqrt(c) * root / p[P_N_UNITS]
        mean_square = c * total_sq / p[P_N_UNITS]
        v[2] = p[P_K_TORQUE] * math.sqrt(max(mean_square - mean * mean, 0.0)) * scale
    if p[P_K_DEXTERITY] != 0.0:
        v[3] = p[P_K_DEXTERITY] * s[S_FAILS] / m * scale
    v[4] = p[P_MASS_TERM] * scale
    if p[P_K_TRANSLATION] != 0.0:
        v[5] = p[P_K_TRANSLATION] * _translation(s, m, m * p[P_DT], px, py, pz) * scale
    total = 0.0
    for i in range(6):
        delta[i] = now[i] - v[i]
        now[i] = v[i]
        total += v[i]
    reward = s[S_PREVIOUS] - total
    s[S_PREVIOUS] = total
    return reward
