"""How the RL baselines' settings were chosen: a few PPO and SAC variants on Flat, on a tuning seed that the baselines
do not use (100, and 101 for a second look), the deterministic evaluation return and the training episodes' return
along the run.

    python benchmarks/rl_tuning.py VARIANT SEED STEPS [--end-is-terminal]   # one run: one JSON line on stdout
    python benchmarks/rl_tuning.py --all > tuning.jsonl                      # the shipped set (about 20 min)

Variants: ``ppo_base`` (the first baselines' PPO: 1024 steps, batch 64 per update, no KL limit), ``ppo_big``
(8192 steps, batch 256), ``ppo_big_slow`` (the same at a third of the learning rate, 5 epochs), ``ppo_big_kl``
(8192 steps, batch 256, ``target_kl`` 0.01: the baselines' PPO, ``hexapod_gym.envs.baselines.ppo_kwargs``),
``sac_base`` (the baselines' SAC), ``sac_ent`` (a fixed entropy coefficient 0.001), ``sac_ent_lr`` (the same at
a third of the learning rate).  ``--end-is-terminal``: the learner is told that the protocol's end terminates the
episode (it is truncated in the env's contract, and stable-baselines3 then bootstraps from the critic).  Every run
is deterministic (one CPU thread); the evaluation curve has 11 points, the training return is the mean of the last
10 training episodes.  Needs the ``rl`` extra.
"""

from __future__ import annotations

import json
import sys
import time
from pathlib import Path

import numpy as np

HERE = Path(__file__).resolve().parent

#: the shipped set: (variant, seed, steps, end_is_terminal)
ALL = [("ppo_big_slow", 100, 98304, False), ("ppo_big", 100, 98304, False), ("ppo_big_kl", 100, 98304, False),
       ("sac_ent_lr", 100, 24500, False), ("sac_ent", 100, 24500, False), ("ppo_big", 101, 98304, False),
       ("ppo_big_kl", 100, 98304, True), ("sac_base", 100, 24500, True), ("sac_ent", 100, 24500, True),
       ("ppo_base", 100, 98304, True)]


def variants() -> dict:
    """Each variant as its difference from the baselines' settings (``target_kl=None``: SB3's default, no limit)."""
    from hexapod_gym.envs.baselines import ppo_kwargs, sac_kwargs

    return {
        "ppo_base": ("ppo", dict(ppo_kwargs(), n_steps=1024, batch_size=64, target_kl=None)),
        "ppo_big": ("ppo", dict(ppo_kwargs(), target_kl=None)),
        "ppo_big_slow": ("ppo", dict(ppo_kwargs(), target_kl=None, learning_rate=3e-5, n_epochs=5)),
        "ppo_big_kl": ("ppo", ppo_kwargs()),
        "sac_base": ("sac", sac_kwargs()),
        "sac_ent": ("sac", dict(sac_kwargs(), ent_coef=1e-3)),
        "sac_ent_lr": ("sac", dict(sac_kwargs(), ent_coef=1e-3, learning_rate=1e-4)),
    }


def run(name: str, seed: int, steps: int, end_is_terminal: bool) -> dict:
    import gymnasium as gym
    import torch
    from stable_baselines3 import PPO, SAC
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    sys.path.insert(0, str(HERE))
    import rl_baselines as rb

    torch.set_num_threads(1)

    class EndIsTerminal(gym.Wrapper):
        def step(self, action):
            obs, reward, terminated, truncated, info = self.env.step(action)
            return obs, reward, terminated or truncated, False, info

    algo, kwargs = variants()[name]
    base = rb.make_env(rb.SCENARIOS["flat"])
    env = Monitor(EndIsTerminal(base) if end_is_terminal else base)
    eval_env = rb.make_env(rb.SCENARIOS["flat"])
    model = (PPO if algo == "ppo" else SAC)("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **kwargs)
    every = steps // 10
    rows = [(0, rb.episode_return(model, eval_env), None)]

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % every == 0:
                train = [e["r"] for e in self.model.ep_info_buffer][-10:]
                rows.append((self.num_timesteps, rb.episode_return(self.model, eval_env),
                             float(np.mean(train)) if train else None))
            return True

    t = time.perf_counter()
    model.learn(total_timesteps=steps, callback=Evaluate())
    return {"name": name + ("_T" if end_is_terminal else ""), "seed": seed, "s": round(time.perf_counter() - t),
            "curve": [(s, round(e, 3), None if tr is None else round(tr, 3)) for s, e, tr in rows]}


def main(argv: list[str]) -> int:
    if argv == ["--all"]:
        for job in ALL:
            print(json.dumps(run(*job)), flush=True)
        return 0
    if len(argv) not in (3, 4) or argv[0] not in variants() or (len(argv) == 4 and argv[3] != "--end-is-terminal"):
        raise SystemExit(f"usage: rl_tuning.py VARIANT SEED STEPS [--end-is-terminal] | --all; "
                         f"VARIANT one of {', '.join(variants())}")
    from hexapod_gym._validate import parse_integer
    from optimizers.base import MAX_SEED

    try:
        seed, steps = parse_integer("SEED", argv[1], 0, MAX_SEED), parse_integer("STEPS", argv[2], 1)
    except ValueError as exc:
        raise SystemExit(f"rl_tuning.py: {exc}") from None
    print(json.dumps(run(argv[0], seed, steps, len(argv) == 4)))
    return 0


if __name__ == "__main__":
    sys.exit(main(sys.argv[1:]))
