"""A native Gymnasium vector env over morphologies: N Szabad(ka)-III bodies stepped by one MuJoCo call per step.

``gym.make_vec("Szabadka3-Uphill30-v0", num_envs=N, vectorization_mode="vector_entry_point")`` builds a
:class:`SzabadkaVectorEnv`; ``reset(options={"morphology": [m_1, …, m_N]})`` gives sub-env ``i`` the body
``m_i`` (each item anything ``SzabadkaEnv.reset`` accepts).  Every sub-env is a full
:class:`~hexapod_gym.envs.szabadka.SzabadkaEnv` — the same observation, action, reward and ``info``, bit for
bit — except that the physics of all the sub-envs that step is one ``mujoco.batch`` call per control period
(:class:`~hexapod_gym.batch.BatchSimulation`, on ``threads`` threads, the GIL released), instead of N
processes exchanging observations and the episode's ``Trace`` through pipes.
"""

from __future__ import annotations

from typing import Any

import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from .._validate import integer
from ..batch import BatchSimulation
from ..morphology import Morphology
from .szabadka import SzabadkaEnv

__all__ = ["SzabadkaVectorEnv", "make_named_vector_env"]


class SzabadkaVectorEnv(VectorEnv):
    r"""
    ``num_envs`` :class:`~hexapod_gym.envs.szabadka.SzabadkaEnv`\ s of one scenario, stepped together.

    ## Spaces
    ``observation_space``: ``Box(-inf, inf, (num_envs, 67), float64)``, each row the single env's
    observation; ``action_space``: ``Box(…, (num_envs, 24), float32)``, each row the single env's action.

    ## Reset
    ``reset(seed=…, options={"morphology": [m_1, …, m_N], "reset_mask": mask})``: ``seed`` an int (sub-env
    ``i`` gets ``seed + i``, as in ``SyncVectorEnv``), a list of N seeds or ``None``; the morphology list has one
    item per sub-env (without it every sub-env keeps its body, or draws one from its ``morphology_sampler``).
    ``reset_mask``, a boolean array of shape ``(num_envs,)`` with at least one ``True`` (Gymnasium's option):
    only those sub-envs are reset (the others keep their state and observation row; the seeds and bodies of
    the others are not used).  ``infos`` are Gymnasium's vector infos: each key an array over the sub-envs with
    its ``_key`` mask.

    ## Autoreset
    ``autoreset_mode`` (``gym.make_vec(..., autoreset_mode=…)``; an ``AutoresetMode``, its name or value, default
    ``NEXT_STEP``; the one in use is ``metadata["autoreset_mode"]``), Gymnasium 1.x's three modes, as
    ``SyncVectorEnv`` has them:

    * ``NEXT_STEP``: after a sub-env's episode ends, its next ``step`` ignores its action and resets it,
      returning the first observation, reward 0, not terminated, not truncated and the reset's info;
    * ``SAME_STEP``: the step that ends an episode resets the sub-env at once: it returns the new episode's
      first observation with the ending step's reward, termination and truncation; the last observation and the
      ending step's info are in ``infos["final_obs"]`` and ``infos["final_info"]``, the reset's info at the top;
    * ``DISABLED``: nothing resets by itself; a sub-env whose episode ended is reset with
      ``reset(options={"reset_mask": mask})`` before it steps again (stepping it is a ``ResetNeeded`` error).

    A reset without a seed (every autoreset) continues the sub-env's random generator: a body sampler draws the
    next body from it, so the sequence of bodies follows from the first ``reset(seed=…)``.

    ## Arguments
    ``num_envs`` (≥ 1), ``threads``: threads of the physics call (default 1: the calling thread),
    ``autoreset_mode`` (above), and every argument of ``SzabadkaEnv`` (``scenario_id`` for a named id; the
    registered ids pass it).
    """

    #: the autoreset modes offered (``autoreset_mode=``)
    AUTORESET_MODES = (AutoresetMode.NEXT_STEP, AutoresetMode.SAME_STEP, AutoresetMode.DISABLED)
    metadata = {"autoreset_mode": AutoresetMode.NEXT_STEP, "render_modes": ["rgb_array"], "render_fps": 100}

    def __init__(self, num_envs: int = 1, *, threads: int = 1, scenario_id: str | None = None,
                 max_episode_steps: int | None = None, autoreset_mode: AutoresetMode | str = AutoresetMode.NEXT_STEP,
                 **env_kwargs):
        num_envs, threads = integer("num_envs", num_envs, 1), integer("threads", threads, 1)
        by_text = {m.value: m for m in self.AUTORESET_MODES} | {m.name: m for m in self.AUTORESET_MODES}
        if isinstance(autoreset_mode, AutoresetMode):
            mode = autoreset_mode
        elif isinstance(autoreset_mode, str) and autoreset_mode in by_text:
            mode = by_text[autoreset_mode]
        else:
            raise ValueError(f"autoreset_mode must be an AutoresetMode or one of {sorted(by_text)}, got "
                             f"{autoreset_mode!r}")
        if env_kwargs.get("render_mode") not in (None, "rgb_array"):
            raise ValueError(f"render_mode {env_kwargs['render_mode']!r} is not offered by the vector env; valid: "
                             "None, 'rgb_array'")
        if scenario_id is not None:
            from . import make_named_env

            self.envs = tuple(make_named_env(scenario_id, **env_kwargs) for _ in range(int(num_envs)))
        else:
            self.envs = tuple(SzabadkaEnv(**env_kwargs) for _ in range(int(num_envs)))
        # gym.make_vec passes the id's max_episode_steps; each sub-env ends with its protocol, which no shorter
        # limit may cut (the episode's fitness arrives with its last step)
        steps = self.envs[0].episode_steps
        if max_episode_steps is not None and max_episode_steps != -1 and max_episode_steps < steps:
            raise ValueError(f"max_episode_steps={max_episode_steps} would cut the {steps}-step episode before its "
                             f"fitness; the vector env's sub-envs end with their protocol (give None or ≥ {steps})")
        self.num_envs, self.threads = int(num_envs), int(threads)
        first = self.envs[0]
        self.single_observation_space, self.single_action_space = first.observation_space, first.action_space
        self.observation_space = batch_space(first.observation_space, self.num_envs)
        self.action_space = batch_space(first.action_space, self.num_envs)
        self.render_mode = first.render_mode
        self.metadata = dict(self.metadata, autoreset_mode=mode)
        self.autoreset_mode = mode
        self._batch: BatchSimulation | None = None
        self._observations = np.zeros((self.num_envs, first.observation_space.shape[0]))
        self._rewards = np.zeros(self.num_envs)
        self._terminations = np.zeros(self.num_envs, dtype=np.bool_)
        self._truncations = np.zeros(self.num_envs, dtype=np.bool_)
        self._autoreset_envs = np.zeros(self.num_envs, dtype=np.bool_)

    def _sync(self) -> None:
        """Give the batch each sub-env's current simulation (a new morphology rebuilds it at reset)."""
        sims = [env.simulation for env in self.envs]
        if self._batch is None:
            self._batch = BatchSimulation(sims, threads=self.threads)
            return
        for i, sim in enumerate(sims):
            if self._batch.members[i] is not sim:
                self._batch.set_member(i, sim)

    def reset(self, *, seed: int | list[int | None] | None = None, options: dict[str, Any] | None = None):
        """Reset every sub-env (class docstring).  Every argument is checked before any sub-env is touched: a
        refused reset leaves all of them as they were."""
        n = self.num_envs
        seeds = _seeds(seed, n)
        options = dict(options or {})
        unknown = set(options) - {"morphology", "reset_mask"}
        if unknown:
            raise ValueError(f"unknown reset option(s) {sorted(unknown)}; valid: 'morphology', 'reset_mask'")
        mask = _reset_mask(options.get("reset_mask"), n)
        bodies = options.get("morphology")
        if bodies is not None:
            if isinstance(bodies, (dict, str)) or not hasattr(bodies, "__len__") or len(bodies) != n:
                raise ValueError(f"options['morphology'] must be a list of num_envs={n} morphologies (one per "
                                 f"sub-env), got {type(bodies).__name__}")
            checked = []
            for i, body in enumerate(bodies):
                try:
                    checked.append(Morphology.coerce(body))
                except ValueError as exc:
                    raise ValueError(f"options['morphology'][{i}]: {exc}") from None
            bodies = checked
        infos: dict[str, Any] = {}
        for i, env in enumerate(self.envs):
            if not mask[i]:
                continue
            opts = None if bodies is None else {"morphology": bodies[i]}
            self._observations[i], info = env.reset(seed=seeds[i], options=opts)
            infos = self._add_info(infos, info, i)
        self._terminations[mask] = self._truncations[mask] = self._autoreset_envs[mask] = False
        self._sync()
        return self._observations.copy(), infos

    def step(self, actions):
        if self._batch is None:
            from gymnasium.error import ResetNeeded

            raise ResetNeeded("call reset() before using the vector environment")
        a = np.asarray(actions)
        if a.shape != (self.num_envs,) + self.single_action_space.shape:
            raise ValueError(f"actions must have shape {(self.num_envs,) + self.single_action_space.shape}, "
                             f"got {a.shape}")
        envs = self.envs
        reset_infos, begun = {}, {}
        stepping = []
        mode = self.autoreset_mode
        if mode == AutoresetMode.DISABLED and self._autoreset_envs.any():
            from gymnasium.error import ResetNeeded

            ended = np.flatnonzero(self._autoreset_envs).tolist()
            raise ResetNeeded(f"the episodes of sub-env(s) {ended} have ended; with autoreset_mode=DISABLED reset "
                              f"them with reset(options={{'reset_mask': mask}}) before stepping")
        for i, env in enumerate(envs):
            if self._autoreset_envs[i] and mode == AutoresetMode.NEXT_STEP:
                self._observations[i], reset_infos[i] = env.reset()
            else:
                stepping.append(i)
        # every sub-env's action checked before any of them is touched (a refused step changes nothing)
        ctrls, targets = [None] * self.num_envs, [None] * self.num_envs
        for i in stepping:
            ctrls[i], targets[i] = envs[i].step_targets(a[i])
        for i in stepping:
            begun[i] = envs[i].begin_step()
        if reset_infos:  # a reset may have drawn a new body
            self._sync()
        self._batch.advance(ctrls, targets, members=stepping)
        step_infos, same_step_resets = [], 0
        for i, env in enumerate(envs):
            if i in reset_infos:
                self._rewards[i], self._terminations[i], self._truncations[i] = 0.0, False, False
                step_infos.append(reset_infos[i])
            else:
                (self._observations[i], self._rewards[i], self._terminations[i], self._truncations[i],
                 info) = env.end_step(begun[i])
                if mode == AutoresetMode.SAME_STEP and (self._terminations[i] or self._truncations[i]):
                    final = {"final_obs": self._observations[i].copy(), "final_info": info}
                    self._observations[i], info = env.reset()
                    info = {**final, **info}
                    same_step_resets += 1
                step_infos.append(info)
        if same_step_resets:
            self._sync()  # a reset may have drawn a new body
        np.logical_or(self._terminations, self._truncations, out=self._autoreset_envs)
        return (self._observations.copy(), self._rewards.copy(), self._terminations.copy(),
                self._truncations.copy(), self._vector_infos(step_infos))

    def _vector_infos(self, infos: list[dict]) -> dict[str, Any]:
        """Gymnasium's vector infos of the sub-envs' ``infos`` (``VectorEnv._add_info`` of each in turn); a step
        whose infos hold only floats (the per-step reward terms) builds each key's array in one call."""
        if all(type(v) is float for info in infos for v in info.values()):
            keys: dict[str, tuple[list, list]] = {}
            for i, info in enumerate(infos):
                for key, value in info.items():
                    got = keys.get(key)
                    if got is None:
                        keys[key] = got = ([], [])
                    got[0].append(i)
                    got[1].append(value)
            out: dict[str, Any] = {}
            for key, (idx, values) in keys.items():
                array, mask = np.zeros(self.num_envs), np.zeros(self.num_envs, dtype=np.bool_)
                array[idx], mask[idx] = values, True
                out[key], out[f"_{key}"] = array, mask
            return out
        out = {}
        for i, info in enumerate(infos):
            out = self._add_info(out, info, i)
        return out

    def render(self):
        """Each sub-env's frame (``render_mode="rgb_array"``), as a tuple."""
        if self.render_mode is None:
            return None
        return tuple(env.render() for env in self.envs)

    def close_extras(self, **kwargs) -> None:
        for env in self.envs:
            env.close()


def _reset_mask(mask, n: int) -> np.ndarray:
    """``options["reset_mask"]`` checked as ``SyncVectorEnv`` checks it (``None``: every sub-env)."""
    if mask is None:
        return np.ones(n, dtype=np.bool_)
    if not isinstance(mask, np.ndarray) or mask.dtype != np.bool_ or mask.shape != (n,) or not mask.any():
        got = f"shape {mask.shape} of {mask.dtype}" if isinstance(mask, np.ndarray) else type(mask).__name__
        raise ValueError(f"options['reset_mask'] must be a numpy bool array of shape ({n},) with at least one True, "
                         f"got {got}" + (" with no True" if isinstance(mask, np.ndarray) and mask.shape == (n,)
                                         and mask.dtype == np.bool_ else ""))
    return mask


def _seeds(seed, n: int) -> list[int | None]:
    """Each sub-env's seed from ``reset``'s ``seed``: ``None``, an int (sub-env ``i`` gets ``seed + i``) or a list
    of ``n`` ints or ``None``s; seeds are non-negative integers (numpy's generators take no other).  A seed of
    another type is a ``TypeError``, a negative one or a list of another length a ``ValueError``."""
    def integer(value) -> bool:
        return isinstance(value, (int, np.integer)) and not isinstance(value, (bool, np.bool_))

    what = f"None, an int or a list of num_envs={n} seeds (each a non-negative integer or None)"
    if seed is None:
        return [None] * n
    if integer(seed):
        if seed < 0:
            raise ValueError(f"seed must be {what}, got {seed!r}")
        return [int(seed) + i for i in range(n)]
    if not isinstance(seed, (list, tuple)):
        raise TypeError(f"seed must be {what}, got {type(seed).__name__} {seed!r:.60}")
    seeds = list(seed)
    if len(seeds) != n:
        raise ValueError(f"seed must be {what}, got {len(seeds)} seeds")
    for i, s in enumerate(seeds):
        if s is not None and not integer(s):
            raise TypeError(f"seed[{i}] must be None or a non-negative integer, got {type(s).__name__} {s!r:.60}")
        if s is not None and s < 0:
            raise ValueError(f"seed[{i}] must be None or a non-negative integer, got {s!r}")
    return [None if s is None else int(s) for s in seeds]


def make_named_vector_env(scenario_id: str, num_envs: int = 1, **kwargs) -> SzabadkaVectorEnv:
    """The vector env of a named id (``gym.make_vec(id, num_envs=N, vectorization_mode="vector_entry_point")``)."""
    return SzabadkaVectorEnv(num_envs, scenario_id=scenario_id, **kwargs)
