"""Gymnasium registration of every Szabad(ka)-III scenario (SPEC §4, §6)."""

from __future__ import annotations

import gymnasium as gym

from ..scenarios import CATALOGUE, GENERIC_ID, scenario_by_id
from .szabadka import SzabadkaEnv

__all__ = ["SzabadkaEnv", "register_envs", "ENV_IDS", "make_named_env"]

_ENTRY = "hexapod_gym.envs.szabadka:SzabadkaEnv"
_NAMED_ENTRY = "hexapod_gym.envs:make_named_env"
#: the native vector env (``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``) of a named
#: id (which passes its scenario_id) and of the generic one
_VECTOR_ENTRY = ("hexapod_gym.envs.vector:make_named_vector_env", "hexapod_gym.envs.vector:SzabadkaVectorEnv")
#: What a named id fixes (its name says it); friction and everything else may still be given.
_FIXED_BY_ID = ("slope_deg", "payload_kg", "gait")
#: Every registered id: the named scenarios and the generic one.
ENV_IDS: tuple[str, ...] = tuple(s.env_id for s in CATALOGUE) + (GENERIC_ID,)


def register_envs() -> None:
    """Register the ids (idempotent; runs when ``hexapod_gym`` is imported)."""
    for named in CATALOGUE:
        if named.env_id not in gym.registry:
            gym.register(id=named.env_id, entry_point=_NAMED_ENTRY, kwargs=dict(scenario_id=named.env_id),
                         vector_entry_point=_VECTOR_ENTRY[0])
    if GENERIC_ID not in gym.registry:
        gym.register(id=GENERIC_ID, entry_point=_ENTRY, vector_entry_point=_VECTOR_ENTRY[1])
    # the vector-reward (multi-objective) ids, Szabadka3MO-…
    from .multi_objective import register_mo_envs

    register_mo_envs()


def make_named_env(scenario_id: str, **kwargs) -> SzabadkaEnv:
    """The environment of a named id (``gym.make("Szabadka3-Uphill30-v0", **kwargs)``).

    The id fixes the slope, payload and gait: giving one of them is an error (use ``Szabadka3-v0`` for
    another scenario) rather than an environment whose name says something else.
    """
    clash = [k for k in _FIXED_BY_ID if k in kwargs]
    if clash:
        raise ValueError(f"{scenario_id} fixes {', '.join(clash)}; for another scenario use "
                         f"gym.make({GENERIC_ID!r}, slope_deg=…, payload_kg=…, gait=…)")
    sc = scenario_by_id(scenario_id).scenario
    kwargs.setdefault("friction", sc.friction)
    return SzabadkaEnv(slope_deg=sc.slope_deg, payload_kg=sc.payload_kg, gait=sc.gait, **kwargs)
