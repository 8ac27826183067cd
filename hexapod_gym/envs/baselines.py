"""The settings of the shipped RL baselines: stable-baselines3's PPO and SAC on the residual-control envs.

``benchmarks/rl_baselines.py`` trains with them and ``examples/co_design.py`` fine-tunes with the same PPO, so that
the numbers of ``benchmarks/reference/rl/`` describe the policies both use.  Keyword arguments only: nothing here
imports stable-baselines3 (the ``rl`` extra).
"""

from __future__ import annotations

__all__ = ["GAMMA", "EXPLORATION", "ppo_kwargs", "sac_kwargs"]

#: undiscounted: the rewards of an episode of fixed length telescope to −fitness, and a discount would let a policy
#: trade the running estimate's early terms against its late ones, which the fitness does not
GAMMA = 1.0
#: gSDE (Raffin et al. 2021): exploration noise held over the episode instead of drawn every 10 ms step; white noise
#: on the joint targets at 100 Hz is a vibration the motors pay for (energy, torque spread, saturation), and it alone
#: scores worse than the built-in gait
EXPLORATION = {"use_sde": True, "sde_sample_freq": -1}


def ppo_kwargs(quick: bool = False) -> dict:
    """PPO's arguments (beside the policy, env, seed and device).  ``gae_lambda`` 1: Monte Carlo advantages (the
    running-fitness reward defeats a critic's bootstrap).  A rollout of 8192 steps (33 episodes) per update and
    ``target_kl`` 0.01: with 1024 steps (4 episodes) and no KL limit the policy's mean drifted away from the built-in
    gait as training went on (``benchmarks/rl_tuning.py``).  ``quick``: a short rollout buffer, for smoke runs."""
    return dict(n_steps=128 if quick else 8192, batch_size=64 if quick else 256, learning_rate=1e-4, gamma=GAMMA,
                gae_lambda=1.0, target_kl=0.01, policy_kwargs={"log_std_init": -3.0}, **EXPLORATION)


def sac_kwargs(quick: bool = False) -> dict:
    """SAC's arguments (beside the policy, env, seed and device).  ``quick``: learning starts after 50 steps."""
    return dict(learning_starts=50 if quick else 490, batch_size=128, buffer_size=200_000, gamma=GAMMA,
                policy_kwargs={"net_arch": [64, 64], "log_std_init": -3.0}, **EXPLORATION)
