"""Minari datasets of the Szabad(ka)-III on flat ground: the built-in gait over the train bodies, and a trained
morphology-conditioned policy over the same bodies.

One episode per train body (``hexapod_gym.envs.bodies.body_set("train")``, in its order, the bodies that cannot
walk included: their episodes end in a fall or walk badly, which is data too) of ``Szabadka3-Flat-v0`` with
``observe_morphology=True`` (observations 67–85: the body, normalised to [-1, 1] over the search box), one
measured cycle and the fitness reward (an episode's return is −fitness), ``action_scale=0.05`` rad: the env of
``rl_baselines.py``, whose policies also see the time in the episode (not stored: the dataset's observations are
the env's 86).  The body
of episode ``i`` is given at its reset, ``options={"morphology": body_i}``, with ``seed=i``.

    python benchmarks/rl_dataset.py                         # szabadka3/flat/built-in-gait-v0, 100 episodes
    python benchmarks/rl_dataset.py --policy runs/rl_models/ppo-morphology_flat_s0.zip   # + the trained policy
    python benchmarks/rl_dataset.py --quick --datasets-path /tmp/minari   # three bodies

The datasets go to Minari's directory (``MINARI_DATASETS_PATH``, default ``~/.minari/datasets``, or
``--datasets-path``); ``minari.load_dataset("szabadka3/flat/built-in-gait-v0")`` loads one.  An existing dataset
of the same id is replaced.  ``--policy``: a stable-baselines3 PPO or SAC ``.zip`` whose observation is the
morphology-conditioned one with the time (87 values) (``benchmarks/rl_baselines.py --models DIR`` saves it as
``ppo-morphology_flat_s0.zip``).
"""

from __future__ import annotations

import argparse
import os
from pathlib import Path

import numpy as np

import hexapod_gym  # noqa: F401  (registers the ids)

ENV_ID = "Szabadka3-Flat-v0"
BUILT_IN_ID = "szabadka3/flat/built-in-gait-v0"
POLICY_ID = "szabadka3/flat/ppo-morphology-v0"


def collect(dataset_id: str, bodies, policy=None, *, description: str, algorithm: str):
    """One episode per body with ``policy`` (``None``: the zero action, the built-in gait); the Minari dataset
    (Arrow format; written from episode buffers, which needs neither jax nor h5py)."""
    import minari
    from minari.data_collector import EpisodeBuffer

    if dataset_id in minari.list_local_datasets():
        minari.delete_dataset(dataset_id)
    from hexapod_gym.envs.baselines import make_env  # the baselines' env: the policies saw the time as well

    env = make_env(ENV_ID, observe_morphology=True)
    n_obs = env.unwrapped.observation_space.shape[0]  # the env's own observation, without the time
    zero = np.zeros(env.action_space.shape, np.float32)
    episodes = []
    for i, body in enumerate(bodies):
        obs, _ = env.reset(seed=i, options={"morphology": body})
        observations, actions, rewards, terminations, truncations = [obs[:n_obs]], [], [], [], []
        done = False
        while not done:
            a = zero if policy is None else np.clip(policy.predict(obs, deterministic=True)[0], -1.0, 1.0)
            obs, r, terminated, truncated, _ = env.step(a)
            observations.append(obs[:n_obs])
            actions.append(np.asarray(a, np.float32))
            rewards.append(r)
            terminations.append(terminated)
            truncations.append(truncated)
            done = terminated or truncated
        episodes.append(EpisodeBuffer(id=i, seed=i, observations=np.array(observations),
                                      actions=np.array(actions), rewards=rewards, terminations=terminations,
                                      truncations=truncations))
    dataset = minari.create_dataset_from_buffers(
        dataset_id, episodes, env=env.unwrapped.spec, eval_env=env.unwrapped.spec, algorithm_name=algorithm,
        author="hexapod-gym", description=description, code_permalink="benchmarks/rl_dataset.py", data_format="arrow",
        requirements=[f"hexapod-gym=={hexapod_gym.__version__}"])
    env.close()
    return dataset


def main(argv=None) -> list[str]:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--datasets-path", type=Path, default=None, help="Minari's dataset directory (else "
                    "MINARI_DATASETS_PATH or ~/.minari/datasets)")
    ap.add_argument("--policy", type=Path, default=None, help="a trained SB3 model (.zip) to record as well")
    ap.add_argument("--quick", action="store_true", help="the first three train bodies")
    args = ap.parse_args(argv)
    if args.datasets_path is not None:
        os.environ["MINARI_DATASETS_PATH"] = str(args.datasets_path.resolve())
    try:
        import minari  # noqa: F401
    except ImportError:
        raise SystemExit("this command needs minari: pip install 'hexapod-gym[rl]'") from None
    from hexapod_gym.envs.bodies import body_set

    bodies = body_set("train")[:3] if args.quick else body_set("train")
    made = [collect(BUILT_IN_ID, bodies, description="The built-in ripple gait (zero residual action) of each "
                    "train body on flat ground, one measured cycle.", algorithm="built-in gait (zero action)")]
    if args.policy is not None:
        if not args.policy.is_file():
            raise SystemExit(f"--policy {args.policy}: no such file")
        from stable_baselines3 import PPO, SAC

        model = (SAC if "sac" in args.policy.name.lower() else PPO).load(args.policy, device="cpu")
        if model.observation_space.shape != (87,):
            raise SystemExit(f"--policy {args.policy}: its observation has shape {model.observation_space.shape}; "
                             "the dataset's policy observes the body and the time (shape (87,), as the "
                             "morphology-conditioned policy of rl_baselines.py)")
        made.append(collect(POLICY_ID, bodies, model, description=f"The policy {args.policy.name} (residual on "
                            "the built-in gait, deterministic) on each train body, flat ground, one measured cycle.",
                            algorithm=f"stable-baselines3 {type(model).__name__}, residual control"))
    for d in made:
        returns = [float(np.sum(ep.rewards)) for ep in d.iterate_episodes()]
        print(f"{d.spec.dataset_id}: {d.total_episodes} episodes, {d.total_steps} steps, mean return "
              f"{np.mean(returns):.4f}")
    return [d.spec.dataset_id for d in made]


if __name__ == "__main__":
    main()
