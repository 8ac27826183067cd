"""Gymnasium registration of every Szabad(ka)-III scenario."""

from __future__ import annotations

import gymnasium as gym

from ..constants import DEFAULT_CONSTANTS
from ..gait import protocol_steps
from ..scenarios import CATALOGUE, GENERIC_ID, named_env_kwargs, scenario_by_id
from .multi_objective import register_mo_envs
from .szabadka import SzabadkaEnv

__all__ = ["SzabadkaEnv", "register_envs", "ENV_IDS", "make_named_env", "make_generic_env", "default_episode_steps"]

_ENTRY = "hexapod_gym.envs:make_generic_env"
_NAMED_ENTRY = "hexapod_gym.envs:make_named_env"
#: the native vector env (``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``) of a named
#: id (which passes its scenario_id) and of the generic one
_VECTOR_ENTRY = ("hexapod_gym.envs.vector:make_named_vector_env", "hexapod_gym.envs.vector:SzabadkaVectorEnv")
#: Every registered id: the named scenarios and the generic one.
ENV_IDS: tuple[str, ...] = tuple(s.env_id for s in CATALOGUE) + (GENERIC_ID,)


def default_episode_steps(scenario=None) -> int:
    """Steps of a complete episode of the default protocol (settle, warm-up, measured cycles at the control rate):
    the same in every scenario (``scenario`` is accepted for that reason) and for every morphology."""
    return protocol_steps(DEFAULT_CONSTANTS)


def register_envs() -> None:
    """Register the ids (idempotent; runs when ``hexapod_gym`` is imported).

    ``max_episode_steps``: the default protocol's episode length (the env also truncates itself there).
    """
    for named in CATALOGUE:
        if named.env_id not in gym.registry:
            gym.register(id=named.env_id, entry_point=_NAMED_ENTRY, kwargs=dict(scenario_id=named.env_id),
                         vector_entry_point=_VECTOR_ENTRY[0], max_episode_steps=default_episode_steps(named.scenario))
    if GENERIC_ID not in gym.registry:
        gym.register(id=GENERIC_ID, entry_point=_ENTRY, vector_entry_point=_VECTOR_ENTRY[1],
                     max_episode_steps=default_episode_steps())
    register_mo_envs()  # the vector-reward (multi-objective) ids, Szabadka3MO-…


def _warn_if_cut(env: SzabadkaEnv, env_id: str) -> SzabadkaEnv:
    limit = gym.spec(env_id).max_episode_steps if env_id in gym.registry else None
    if limit is not None and env.episode_steps > limit:
        gym.logger.warn(f"{env_id}: this env's episode has {env.episode_steps} steps, more than the id's "
                        f"max_episode_steps={limit}; unless gym.make got max_episode_steps={env.episode_steps} "
                        f"(or -1), Gymnasium's TimeLimit ends the episode before its fitness")
    return env


def make_generic_env(**kwargs) -> SzabadkaEnv:
    """The environment of ``Szabadka3-v0`` (``gym.make("Szabadka3-v0", slope_deg=…, payload_kg=…, …)``)."""
    return _warn_if_cut(SzabadkaEnv(**kwargs), GENERIC_ID)


def make_named_env(scenario_id: str, **kwargs) -> SzabadkaEnv:
    """The environment of a named id (``gym.make("Szabadka3-Uphill30-v0", **kwargs)``).

    The id fixes the slope, payload and gait: giving one of them is an error (use ``Szabadka3-v0`` for
    another scenario) rather than an environment whose name says something else.
    """
    return _warn_if_cut(SzabadkaEnv(**named_env_kwargs(scenario_id, kwargs)), scenario_by_id(scenario_id).env_id)
