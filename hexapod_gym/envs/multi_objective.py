"""Multi-objective environments: the Szabad(ka)-III scenarios with a vector reward (MO-Gymnasium's convention).

Registered as ``Szabadka3MO-<scenario>-v0`` (e.g. ``Szabadka3MO-Uphill30-v0``) for every named scenario, and
``Szabadka3MO-v0`` (generic: ``slope_deg=``, ``payload_kg=``, ``friction=``, ``gait=``).  As MO-Gymnasium's
environments do, ``env.reward_space`` is a ``Box`` and ``env.reward_dim`` its length, ``step`` returns a numpy
reward vector, and the ids are registered with ``disable_env_checker=True`` (Gymnasium's checker wants a
scalar reward); ``mo_gymnasium.make`` and its wrappers (``LinearReward``, ...) apply unchanged.

:func:`objective_vector` is the one definition of a scenario's objective vector, shared with
``hexapod_gym.app.mo_problem.HexapodMOProblem`` (which combines it over a scenario set with Eq. 13's weights).
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from ..fitness import EvaluationSettings, weighted_terms
from ..scenarios import CATALOGUE, named_env_kwargs
from .szabadka import SzabadkaEnv

__all__ = ["SzabadkaMOEnv", "objective_vector", "register_mo_envs", "MO_ENV_IDS", "MO_GENERIC_ID",
           "EQ12_OBJECTIVES", "RUNNING_OBJECTIVES"]

#: The objectives of Eq. 12 (besides the dexterity penalty), the default reward components.
EQ12_OBJECTIVES = ("energy", "rotation", "torque")
#: The objectives a per-step share can be estimated for (``envs/running_fitness.py``).
RUNNING_OBJECTIVES = ("energy", "rotation", "torque", "mass", "translation")
MO_GENERIC_ID = "Szabadka3MO-v0"
#: Every multi-objective id: one per named scenario, and the generic one.
MO_ENV_IDS: tuple[str, ...] = (tuple(s.env_id.replace("Szabadka3-", "Szabadka3MO-") for s in CATALOGUE)
                               + (MO_GENERIC_ID,))
_FAILED = ("fell", "diverged", "no_progress")


def objective_vector(objectives: Mapping[str, float], reference: Mapping[str, float], scenario_fitness: float,
                     names: Sequence[str], dexterity_weight: float) -> np.ndarray:
    """One scenario's objective vector ``g_o``, ``o`` in ``names``.

    ``g_o = f_o / f⁰_o + w_d·f_d`` for a run that completed and walked (``f⁰``: the initial structure's
    objectives, ``reference``; ``f_d`` the dexterity penalty, ``w_d`` its weight, 1 in Eq. 12);
    ``g_o = scenario_fitness`` (the fall penalty ``fall_penalty·(2 − c)`` of ``fitness.scenario_fitness``) on
    every objective when it fell, diverged or made no progress.  ``objectives`` and ``reference`` map names
    to values (``Objectives.as_dict()``; for ``objectives`` the flags ``fell``, ``diverged``, ``no_progress``).
    """
    if any(bool(objectives.get(flag, False)) for flag in _FAILED):
        return np.full(len(names), float(scenario_fitness))
    # the scalar fitness's normalisation with unit weights (1·f/f⁰ is f/f⁰ exactly), the IK penalty on each
    terms = weighted_terms(objectives, reference, [(o, 1.0) for o in names] + [("dexterity", dexterity_weight)])
    return np.array([terms[o] + terms["dexterity"] for o in names])


class SzabadkaMOEnv(SzabadkaEnv):
    r"""
    ## Description
    :class:`~hexapod_gym.envs.szabadka.SzabadkaEnv` (same scenario, morphology at ``reset``, observation,
    action, episode end and ``info``) with a **vector reward**, one component per objective of
    ``objectives`` (default Eq. 12's: energy f_E, rotation f_r, torque differences f_τ).

    ## Reward Space
    ``Box(-inf, inf, (len(objectives),), float64)``; component ``o`` of step ``m``'s reward is the scalar
    fitness reward's share of objective ``o`` (``info["reward_<o>"]``: ``−(F_{m,o} − F_{m−1,o})`` of the
    running estimate, see ``envs/running_fitness.py``) plus the dexterity share ``info["reward_dexterity"]``
    (the IK penalty counts on every objective).  For a run that fell, diverged or made no progress the last
    step adds the penalty in place of the estimate (``info["reward_vector_penalty"]``); then, for every run,
    ``info["reward_vector_correction"]``, rounding only (≤ 1e-9·|g|, tested), so that the **episode sum is minus
    the objective vector** of :func:`objective_vector`::

        Σ_m r_m = −g,   g_o = f_o / f⁰_o + f_d   (a completed walk; f⁰ the initial structure's in this scenario)
                        g_o = fall_penalty·(2 − c) on every objective (a fall, divergence or no progress)

    so the initial structure's episode sums to (−1, −1, −1).  The components add up to the scalar
    environment's per-step reward (Eq. 12) except for the dexterity share, counted once per objective.
    The final ``info`` also holds ``objective_vector`` (``g``) and ``objective_names``.

    ## Arguments
    Those of :class:`SzabadkaEnv` except ``reward`` (always the fitness reward) and ``weights`` (the
    objectives are weighted 1, the dexterity penalty 1, as in Eq. 12), plus ``objectives``: names of
    :data:`RUNNING_OBJECTIVES` (default :data:`EQ12_OBJECTIVES`).
    """

    def __init__(self, *args, objectives: Sequence[str] = EQ12_OBJECTIVES, **kwargs):
        for key in ("reward", "weights"):
            if key in kwargs:
                raise ValueError(f"{type(self).__name__} does not take {key!r}: its reward is the vector of the "
                                 f"objectives (choose them with objectives=…)")
        names = tuple(objectives)
        if not names or len(set(names)) != len(names) or any(o not in RUNNING_OBJECTIVES for o in names):
            raise ValueError(f"objectives must be distinct names of {', '.join(RUNNING_OBJECTIVES)}, got {list(names)}")
        settings = kwargs.pop("settings", None) or EvaluationSettings()
        kwargs["settings"] = settings.with_weights({**{o: 1.0 for o in names}, "dexterity": 1.0})
        super().__init__(*args, reward="fitness", **kwargs)
        self.objective_names = names
        self.reward_dim = len(names)
        self.reward_space = spaces.Box(-np.inf, np.inf, shape=(self.reward_dim,), dtype=np.float64)

    def reset(self, *, seed=None, options=None):
        out = super().reset(seed=seed, options=options)
        self._vector_so_far = np.zeros(self.reward_dim)
        return out

    def step(self, action):
        obs, _, terminated, truncated, info = super().step(action)
        shares = np.array([info.get(f"reward_{o}", 0.0) for o in self.objective_names])
        vector = shares + info.get("reward_dexterity", 0.0)
        if terminated or truncated:
            g = objective_vector(info["objectives"], info["reference_objectives"], info["fitness"],
                                 self.objective_names, self.settings.weight_map["dexterity"])
            if "reward_penalty" in info:  # a failed run: its penalty replaces the estimate on every objective
                info["reward_vector_penalty"] = penalty = -g - (self._vector_so_far + vector)
                vector = vector + penalty
            correction = -g - (self._vector_so_far + vector)  # otherwise the shares reach g: rounding only
            vector = vector + correction
            info["reward_vector_correction"] = correction
            info["objective_vector"] = g
            info["objective_names"] = self.objective_names
        self._vector_so_far += vector
        return obs, vector, terminated, truncated, info


def make_named_mo_env(scenario_id: str, **kwargs) -> SzabadkaMOEnv:
    """The multi-objective environment of a named id; the id fixes slope, payload and gait (as the scalar ids)."""
    return SzabadkaMOEnv(**named_env_kwargs(scenario_id, kwargs, MO_GENERIC_ID,
                                          scenario_id.replace("Szabadka3MO-", "Szabadka3-")))


def register_mo_envs() -> None:
    """Register the multi-objective ids (idempotent)."""
    for env_id in MO_ENV_IDS[:-1]:
        if env_id not in gym.registry:
            gym.register(id=env_id, entry_point="hexapod_gym.envs.multi_objective:make_named_mo_env",
                         kwargs=dict(scenario_id=env_id), disable_env_checker=True)
    if MO_GENERIC_ID not in gym.registry:
        gym.register(id=MO_GENERIC_ID, entry_point="hexapod_gym.envs.multi_objective:SzabadkaMOEnv",
                     disable_env_checker=True)
