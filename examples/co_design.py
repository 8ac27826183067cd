"""Co-design: the body optimised around a learned residual gait, against the body optimised for the built-in gait.

An outer CMA-ES (the ``cma`` package) searches three morphology parameters (``--params``, in the paper's search
box, the others at the initial structure) on flat ground.  Two searches with the same CMA-ES seed and budget:

* **built-in gait**: a candidate's score is the built-in gait's return (−fitness) — the paper's design problem;
* **co-design**: a candidate's score is the return of a residual PPO policy (stable-baselines3) after a short
  fine-tuning on that body (``--finetune-steps``), starting each time from one base policy trained on the initial
  structure (``--base-steps``) — a body chosen for what a learned controller makes of it.

Both winners are then scored both ways, so the table shows what each body gives with each controller.  Every run
is deterministic: the same arguments give the same table.

Needs the ``rl`` extra (stable-baselines3, PyTorch; see ``examples/train_residual_ppo.py`` for the two ways to
install PyTorch).

    python examples/co_design.py --quick                     # two generations of three, a few hundred steps
    python examples/co_design.py --out runs/co   # 4 generations of 6, base policy 204 800 steps, fine-tuning 8192

Writes ``evaluations.csv`` (every candidate of both searches) and ``summary.csv`` into ``--out``.
"""

from __future__ import annotations

import argparse
import io
from pathlib import Path

import numpy as np

import hexapod_gym
from hexapod_gym.envs import baselines
from hexapod_gym.envs.baselines import ENV_KWARGS, PPO_STEPS, ppo_kwargs
from hexapod_gym.morphology import PARAMETER_NAMES, Morphology

ENV_ID = "Szabadka3-Flat-v0"


def make_env(body: Morphology):
    return baselines.make_env(ENV_ID, morphology=body)  # the baselines' env: the time in the episode observed


def policy_return(model, body: Morphology) -> float:
    env = make_env(body)
    obs, _ = env.reset(seed=0)
    total, done = 0.0, False
    while not done:
        a = np.clip(model.predict(obs, deterministic=True)[0], -1.0, 1.0)
        obs, r, terminated, truncated, _ = env.step(a)
        total, done = total + r, terminated or truncated
    return total


def built_in_return(body: Morphology) -> float:
    return hexapod_gym.rollout(ENV_ID, body, **{k: v for k, v in ENV_KWARGS.items() if k != "trace_in_info"})[0]


def finetuned_return(base: bytes, body: Morphology, steps: int, seed: int) -> float:
    """The return on ``body`` of the saved policy ``base`` (an SB3 PPO file's bytes) fine-tuned there for ``steps``
    steps; every candidate starts from the same bytes and seed."""
    from stable_baselines3 import PPO

    model = PPO.load(io.BytesIO(base), env=make_env(body), device="cpu", seed=seed)
    model.set_random_seed(seed)
    model.learn(total_timesteps=steps, reset_num_timesteps=True)
    return policy_return(model, body)


def search(score, names, generations: int, popsize: int, seed: int, label: str, log: list):
    """CMA-ES over ``names`` (coordinates in [0, 1] over the search box), maximising ``score(body)``."""
    import cma

    specs = [Morphology.spec(n) for n in names]
    lo, hi = np.array([s.lower for s in specs]), np.array([s.upper for s in specs])

    def body_of(u):
        return Morphology(**dict(zip(names, (lo + np.asarray(u) * (hi - lo)).tolist())))

    x0 = np.clip((Morphology().to_vector()[[PARAMETER_NAMES.index(n) for n in names]] - lo) / (hi - lo), 0.0, 1.0)
    # cma seeds NumPy's global generator with its "seed" option, and takes 0 to mean "from the clock": seed + 1
    es = cma.CMAEvolutionStrategy(x0.tolist(), 0.25, {"popsize": popsize, "seed": seed + 1, "bounds": [0, 1],
                                                      "maxiter": generations, "verbose": -9})
    best = (-np.inf, None)
    for gen in range(generations):
        xs = es.ask()
        values = []
        for k, u in enumerate(xs):
            body = body_of(u)
            v = score(body)
            values.append(-v)
            log.append(dict(search=label, generation=gen, candidate=k, **{n: getattr(body, n) for n in names},
                            score=v))
            if v > best[0]:
                best = (v, body)
        es.tell(xs, values)
        print(f"{label}: generation {gen}, best score so far {best[0]:.4f}", flush=True)
    return best[1]


def main(argv=None) -> dict:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--params", nargs="+", default=["body_height", "trajectory_height", "foot_damping"],
                    help="2–3 morphology parameters to search")
    ap.add_argument("--generations", type=int, default=4)
    ap.add_argument("--popsize", type=int, default=6)
    ap.add_argument("--base-steps", type=int, default=PPO_STEPS, help="PPO steps of the base policy (initial body)")
    ap.add_argument("--finetune-steps", type=int, default=8192, help="PPO steps of each candidate's fine-tuning "
                    "(PPO updates after each rollout of 8192 steps: fewer steps still make one rollout)")
    ap.add_argument("--seed", type=int, default=0)
    ap.add_argument("--out", type=Path, default=Path("runs/co_design"))
    ap.add_argument("--quick", action="store_true", help="two generations of three, 256 base and 128 fine-tuning "
                    "steps: checks the pipeline")
    args = ap.parse_args(argv)
    for name in args.params:
        if name not in PARAMETER_NAMES:
            ap.error(f"--params: unknown morphology parameter {name!r}; valid: {', '.join(PARAMETER_NAMES)}")
    if not 2 <= len(set(args.params)) == len(args.params) <= 3:
        ap.error(f"--params must name 2 or 3 different parameters, got {args.params}")
    if args.quick:
        args.generations, args.popsize, args.base_steps, args.finetune_steps = 2, 3, 256, 128
    for name in ("generations", "base_steps", "finetune_steps"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be an integer in [1, inf), got {getattr(args, name)}")
    if args.popsize < 2:
        ap.error(f"--popsize must be an integer in [2, inf), got {args.popsize}")
    try:
        import torch
        from stable_baselines3 import PPO
    except ImportError:
        raise SystemExit("this example needs the rl extra (stable-baselines3, torch): see "
                         "examples/train_residual_ppo.py for the install") from None
    import pandas as pd

    torch.set_num_threads(1)
    # the baselines' PPO (hexapod_gym.envs.baselines says why): undiscounted, Monte Carlo advantages, exploration
    # held over the episode (gSDE)
    base = PPO("MlpPolicy", make_env(Morphology()), seed=args.seed, device="cpu", verbose=0, **ppo_kwargs(args.quick))
    base.learn(total_timesteps=args.base_steps)
    buf = io.BytesIO()
    base.save(buf)
    base = buf.getvalue()

    log: list[dict] = []
    designs = {
        "built-in gait": search(built_in_return, args.params, args.generations, args.popsize, args.seed,
                                "built-in gait", log),
        "co-design": search(lambda b: finetuned_return(base, b, args.finetune_steps, args.seed), args.params,
                            args.generations, args.popsize, args.seed, "co-design", log),
        "initial": Morphology(),
    }
    rows = []
    for label, body in designs.items():
        rows.append(dict(body=label, **{n: getattr(body, n) for n in args.params},
                         built_in_return=built_in_return(body),
                         finetuned_policy_return=finetuned_return(base, body, args.finetune_steps, args.seed)))
    args.out.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(log).to_csv(args.out / "evaluations.csv", index=False)
    summary = pd.DataFrame(rows)
    summary.to_csv(args.out / "summary.csv", index=False)
    print(summary.to_string(index=False))
    return {"summary": summary, "evaluations": len(log)}


if __name__ == "__main__":
    main()
