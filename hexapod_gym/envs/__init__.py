"""Gymnasium registration of every Szabad(ka)-III scenario (SPEC §4, §6)."""

from __future__ import annotations

import gymnasium as gym

from ..scenarios import CATALOGUE, GENERIC_ID
from .szabadka import SzabadkaEnv

__all__ = ["SzabadkaEnv", "register_envs", "ENV_IDS"]

_ENTRY = "hexapod_gym.envs.szabadka:SzabadkaEnv"
#: Every registered id: the named scenarios and the generic one.
ENV_IDS: tuple[str, ...] = tuple(s.env_id for s in CATALOGUE) + (GENERIC_ID,)


def register_envs() -> None:
    """Register the ids (idempotent; runs when ``hexapod_gym`` is imported)."""
    for named in CATALOGUE:
        if named.env_id not in gym.registry:
            sc = named.scenario
            gym.register(id=named.env_id, entry_point=_ENTRY,
                         kwargs=dict(slope_deg=sc.slope_deg, payload_kg=sc.payload_kg, gait=sc.gait))
    if GENERIC_ID not in gym.registry:
        gym.register(id=GENERIC_ID, entry_point=_ENTRY)
