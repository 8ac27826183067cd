"""The settings of the shipped RL baselines: the env they learn on and stable-baselines3's PPO and SAC.

``benchmarks/rl_baselines.py`` trains with them, ``examples/train_residual_ppo.py`` trains the same PPO and
``examples/co_design.py`` fine-tunes it, so that the numbers of ``benchmarks/reference/rl/`` describe the policies
all three make.  Keyword arguments and Gymnasium envs only: nothing here imports stable-baselines3 (the ``rl`` extra).
"""

from __future__ import annotations

import gymnasium as gym

__all__ = ["ENV_KWARGS", "GAMMA", "EXPLORATION", "PPO_STEPS", "make_env", "ppo_kwargs", "sac_kwargs"]

#: the env's arguments: one measured cycle per episode (a fitness per 245 steps, the paper's window shortened for the
#: learner's sake), residual actions of 0.05 rad per unit, and no trace in ``info`` (a learner does not read it)
ENV_KWARGS = dict(measured_cycles=1, action_scale=0.05, trace_in_info=False)
#: PPO's environment steps per run: its learning curves have flattened by then (``benchmarks/reference/rl/``,
#: ``iqm_change_last_quarter``)
PPO_STEPS = 204_800

#: undiscounted: the rewards of an episode of fixed length telescope to −fitness, and a discount would let a policy
#: trade the running estimate's early terms against its late ones, which the fitness does not
GAMMA = 1.0
#: gSDE (Raffin et al. 2021): exploration noise held over the episode instead of drawn every 10 ms step; white noise
#: on the joint targets at 100 Hz is a vibration the motors pay for (energy, torque spread, saturation), and it alone
#: scores worse than the built-in gait
EXPLORATION = {"use_sde": True, "sde_sample_freq": -1}


def make_env(env_id: str, **overrides) -> gym.Env:
    """The env every baseline learns and is evaluated on: ``gym.make(env_id, **ENV_KWARGS, **overrides)`` (an override
    replaces the default of the same name) with the time in the episode appended to the observation
    (``TimeAwareObservation``): with one warm-up and one measured cycle the gait phase repeats, and only the time tells
    a warm-up step (reward 0) from a measured one."""
    return gym.wrappers.TimeAwareObservation(gym.make(env_id, **{**ENV_KWARGS, **overrides}), normalize_time=True)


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
