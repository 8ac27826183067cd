"""``rollout``: the zero-action episode of a scenario's environment (return = −fitness; the optimisers' problems
simulate the same built-in gait in batches, ``hexapod_gym.app.problem``, to the same fitness)."""

from __future__ import annotations

from collections import OrderedDict

import numpy as np

__all__ = ["rollout"]

_ENV_CACHE: OrderedDict = OrderedDict()
_CACHE_SIZE = 16


def _env(env_id: str, kwargs: dict):
    import gymnasium as gym

    key = (env_id, tuple(sorted(kwargs.items(), key=lambda kv: kv[0])))
    try:
        hash(key)
    except TypeError:  # unhashable kwargs (a dict of weights, ...): no caching
        key = None
    if key is not None and key in _ENV_CACHE:
        _ENV_CACHE.move_to_end(key)
        return _ENV_CACHE[key]
    env = gym.make(env_id, trace_in_info=False, **kwargs).unwrapped
    if key is not None:
        _ENV_CACHE[key] = env
        while len(_ENV_CACHE) > _CACHE_SIZE:
            _ENV_CACHE.popitem(last=False)[1].close()
    return env


def rollout(env_id: str, morphology=None, *, seed: int | None = 0, keep_trace: bool = False, **env_kwargs):
    """Run the built-in gait (zero action) for one episode of ``env_id`` with ``morphology``.

    Returns ``(episode_return, final_info)``; ``episode_return == −final_info["fitness"]`` for the
    default fitness reward.  Environments are cached per process (keyed by id and kwargs), so repeated
    calls only rebuild the model.  ``keep_trace=True`` adds the episode's ``Trace`` to ``final_info`` (``.to_frame()``
    for the DataFrame).
    """
    import hexapod_gym  # noqa: F401  (registers the ids)

    for key, why in (("trace_in_info", "use keep_trace=True"), ("control", "a rollout runs the built-in gait"),
                     ("reward", "a rollout's return is −fitness")):
        if key in env_kwargs:
            raise ValueError(f"rollout() does not take {key!r}: {why}")
    env = _env(env_id, dict(env_kwargs))
    env.reset(seed=seed, options={"morphology": morphology})
    zero = np.zeros(env.action_space.shape, dtype=env.action_space.dtype)
    total = 0.0
    while True:
        _, reward, terminated, truncated, info = env.step(zero)
        total += reward
        if terminated or truncated:
            break
    if keep_trace:
        info["trace"] = env.episode_trace()
    return total, info
