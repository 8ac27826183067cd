"""Train a residual gait policy with PPO (stable-baselines3) and compare it with the built-in gait.

The policy outputs offsets added to the built-in ripple gait's joint targets (``control="residual"``),
so the zero policy *is* the built-in gait.  With the default fitness reward, an episode's return is minus
the paper's fitness of the scenario (−3 for the initial structure's built-in gait): a policy that earns
more than −3 walks the scenario better than the gait the paper optimised its structure for.

Needs the optional extra ``rl`` (stable-baselines3, PyTorch, Minari), in one of two ways::

    pip install -e '.[rl]'        # all from PyPI: on Linux PyTorch's CUDA build, about 3 GB more
    pip install torch --index-url https://download.pytorch.org/whl/cpu && pip install -e '.[rl]'   # CPU build first

    python examples/train_residual_ppo.py --out runs/ppo
    python examples/train_residual_ppo.py --quick   # a smoke run of a few seconds

It trains the shipped baselines' PPO on their env (``hexapod_gym.envs.baselines``: one measured cycle per episode,
the time in the episode observed), by default for as many steps as they do (``PPO_STEPS``), so its curve is
comparable with ``benchmarks/reference/rl/``.  Writes ``learning_curve.png`` (episode return against environment
steps, with the built-in gait's return as a line) and ``learning_curve.csv`` into ``--out``.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np

import hexapod_gym
from hexapod_gym.envs.baselines import ENV_KWARGS, PPO_STEPS, make_env, ppo_kwargs


def built_in_return(env_id: str, **kwargs) -> float:
    ret, _ = hexapod_gym.rollout(env_id, None, **kwargs)
    return ret


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--env", default="Szabadka3-Flat-v0")
    ap.add_argument("--timesteps", type=int, default=PPO_STEPS, help=f"environment steps (default {PPO_STEPS:,}, "
                    "the baselines')")
    ap.add_argument("--cycles", type=int, default=ENV_KWARGS["measured_cycles"],
                    help="measured gait cycles per episode (default: the baselines')")
    ap.add_argument("--action-scale", type=float, default=ENV_KWARGS["action_scale"],
                    help="residual radians per action unit (default: the baselines')")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/ppo"))
    ap.add_argument("--quick", action="store_true", help="a few hundred steps, to check the pipeline")
    args = ap.parse_args(argv)
    try:
        from stable_baselines3 import PPO
        from stable_baselines3.common.monitor import Monitor
    except ImportError:
        raise SystemExit("this example needs stable-baselines3 and torch: pip install -e '.[rl]' (from PyPI), or "
                         "PyTorch's CPU build first: pip install torch --index-url "
                         "https://download.pytorch.org/whl/cpu && pip install -e '.[rl]'") from None

    if args.timesteps < 1:
        ap.error(f"--timesteps must be a whole number ≥ 1; got {args.timesteps}")
    timesteps = 512 if args.quick else args.timesteps
    env_kwargs = dict(measured_cycles=args.cycles, action_scale=args.action_scale)
    args.out.mkdir(parents=True, exist_ok=True)
    env = Monitor(make_env(args.env, **env_kwargs), str(args.out / "monitor"))
    model = PPO("MlpPolicy", env, seed=args.seed, device="cpu", verbose=0, **ppo_kwargs(args.quick))
    model.learn(total_timesteps=timesteps)
    env.close()

    returns = np.array(env.get_episode_rewards(), dtype=float)
    lengths = np.array(env.get_episode_lengths(), dtype=float)
    steps = np.cumsum(lengths)
    baseline = built_in_return(args.env, **env_kwargs)

    import pandas as pd

    pd.DataFrame({"env_steps": steps, "episode_return": returns}).to_csv(args.out / "learning_curve.csv", index=False)
    from hexapod_gym.plots import pyplot

    plt = pyplot()

    fig, ax = plt.subplots(figsize=(7, 4), dpi=110)
    ax.plot(steps, returns, ".-", alpha=0.6, label="PPO residual policy (episode return)")
    if len(returns) >= 5:
        k = max(2, len(returns) // 10)
        ax.plot(steps[k - 1:], np.convolve(returns, np.ones(k) / k, "valid"), lw=2, label=f"moving mean ({k} episodes)")
    ax.axhline(baseline, color="tab:red", ls="--", label=f"built-in ripple gait ({baseline:.3f})")
    ax.set_xlabel("environment steps (10 ms each)")
    ax.set_ylabel("episode return = −fitness (Eq. 12) [-]")
    ax.set_title(f"Residual gait learning on {args.env}")
    ax.grid(alpha=0.3)
    ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(args.out / "learning_curve.png")
    plt.close(fig)
    print(f"{len(returns)} episodes; last return {returns[-1] if len(returns) else float('nan'):.4f}, "
          f"built-in gait {baseline:.4f}; written {args.out / 'learning_curve.png'}")
    return {"returns": returns, "baseline": baseline}


if __name__ == "__main__":
    main()
