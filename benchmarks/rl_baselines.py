"""RL baselines: PPO and SAC (stable-baselines3) with residual control on Flat and Uphill30, several seeds each,
and one morphology-conditioned PPO policy trained on the train bodies and evaluated on the test bodies.

Every run learns on the fitness reward (an episode's return is −fitness, the built-in gait's −3 on both scenarios
for the initial structure) with one measured cycle per episode and ``action_scale=0.05`` rad; every
``--eval-every`` steps the deterministic policy walks one evaluation episode (the env is deterministic: one
episode is its return).  A run's final return is its last evaluation.  Aggregates are the interquartile mean
(IQM: the mean of the middle 50 % of the runs' scores, ``floor(n/4)`` cut from each end) with a 95 % percentile
bootstrap interval over runs; across scenarios the bootstrap is stratified (runs resampled within each
scenario), as in Agarwal et al., "Deep RL at the edge of the statistical precipice", NeurIPS 2021.

    python benchmarks/rl_baselines.py                  # the shipped set, into benchmarks/reference/rl/
    python benchmarks/rl_baselines.py --quick --out /tmp/rl   # two seeds, a few hundred steps: the pipeline
    python benchmarks/rl_baselines.py --report-only    # the report of the finished runs (report.md)

Each run's curve is written to ``OUT/runs/`` when it finishes; an existing one is not run again (``--fresh``
runs all), so an interrupted set resumes, and ``--report-only`` reports whatever has finished.  One core: the
script sets ``torch.set_num_threads(1)``.
"""

from __future__ import annotations

import argparse
import math
from pathlib import Path

import numpy as np
import pandas as pd

import hexapod_gym  # noqa: F401  (registers the ids)
from hexapod_gym.envs.baselines import PPO_STEPS, make_env

HERE = Path(__file__).resolve().parent
OUT = HERE / "reference" / "rl"
SCENARIOS = {"flat": "Szabadka3-Flat-v0", "uphill30": "Szabadka3-Uphill30-v0"}
ALGOS = ("ppo", "sac")
MORPH_CURVE_BODIES = 4  # the morphology-conditioned run's curve: the mean return over the first train bodies


# ---------------------------------------------------------------------------------------------- statistics
def iqm(scores) -> float:
    """Interquartile mean: the mean of the sorted scores without the lowest and highest ``floor(n/4)``."""
    x = np.sort(np.asarray(scores, dtype=float).ravel())
    k = int(math.floor(0.25 * len(x)))
    return float(x[k:len(x) - k].mean())


def bootstrap_ci(tasks: list, *, reps: int = 10_000, level: float = 0.95, seed: int = 0) -> tuple[float, float]:
    """Percentile bootstrap interval of the IQM of ``tasks`` (a list of per-task score arrays): each repetition
    resamples every task's runs with replacement (stratified by task) and takes the IQM of all of them."""
    rng = np.random.default_rng(seed)
    stats = np.empty(reps)
    for r in range(reps):
        stats[r] = iqm(np.concatenate([np.asarray(t)[rng.integers(0, len(t), len(t))] for t in tasks]))
    lo, hi = np.quantile(stats, [(1 - level) / 2, (1 + level) / 2])
    return float(lo), float(hi)


# ---------------------------------------------------------------------------------------------- training
def episode_return(model, env, options=None) -> float:
    """One deterministic episode of ``model`` (``None``: the built-in gait, the zero action)."""
    obs, _ = env.reset(seed=0, options=options)
    total, done = 0.0, False
    while not done:
        a = np.zeros(env.action_space.shape, np.float32) if model is None else model.predict(obs, deterministic=True)[0]
        obs, r, terminated, truncated, _ = env.step(np.clip(a, env.action_space.low, env.action_space.high))
        total, done = total + r, terminated or truncated
    return total


def make_model(algo: str, env, seed: int, quick: bool):
    from stable_baselines3 import PPO, SAC

    from hexapod_gym.envs.baselines import ppo_kwargs, sac_kwargs

    if algo == "ppo":
        return PPO("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **ppo_kwargs(quick))
    return SAC("MlpPolicy", env, seed=seed, device="cpu", verbose=0, **sac_kwargs(quick))


def train(algo: str, env_id: str, seed: int, steps: int, eval_every: int, quick: bool, *, env_extra=None,
          evaluate=None):
    """Train one run; its curve (steps, eval_return) as a DataFrame, and the model."""
    from stable_baselines3.common.callbacks import BaseCallback
    from stable_baselines3.common.monitor import Monitor

    env = Monitor(make_env(env_id, **(env_extra or {})))
    model = make_model(algo, env, seed, quick)
    eval_env = make_env(env_id, **{k: v for k, v in (env_extra or {}).items() if k != "morphology_sampler"})
    evaluate = evaluate or (lambda m: episode_return(m, eval_env))
    rows = [(0, evaluate(model))]

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % eval_every == 0:
                rows.append((self.num_timesteps, evaluate(self.model)))
            return True

    model.learn(total_timesteps=steps, callback=Evaluate())
    if rows[-1][0] != model.num_timesteps:
        rows.append((model.num_timesteps, evaluate(model)))
    env.close()
    return pd.DataFrame(rows, columns=["steps", "eval_return"]), model, eval_env


def run_set(args) -> None:
    import torch

    torch.set_num_threads(1)
    runs = args.out / "runs"
    runs.mkdir(parents=True, exist_ok=True)
    for algo in args.algos:
        for scen in args.scenarios:
            for seed in range(args.seeds):
                path = runs / f"{algo}_{scen}_s{seed}.csv"
                if path.exists() and not args.fresh:
                    continue
                steps = args.ppo_steps if algo == "ppo" else args.sac_steps
                every = args.ppo_eval_every if algo == "ppo" else args.sac_eval_every
                curve, model, _ = train(algo, SCENARIOS[scen], seed, steps, every, args.quick)
                curve.to_csv(path, index=False)
                if args.models:
                    model.save(args.models / f"{algo}_{scen}_s{seed}")
                print(f"{algo} {scen} seed {seed}: final return {curve.eval_return.iloc[-1]:.4f}", flush=True)
        if algo == "ppo" and args.morph_steps and (args.fresh or not (args.out / "morphology.csv").exists()):
            run_morphology(args)


def run_morphology(args) -> None:
    """PPO on the train bodies (a body drawn per episode), observing the body; its return on every test and
    train body beside the built-in gait's."""
    from hexapod_gym.envs.bodies import body_set, body_set_rows

    train_bodies = body_set("train")

    def sampler(rng):
        return train_bodies[int(rng.integers(len(train_bodies)))]

    extra = dict(observe_morphology=True, morphology_sampler=sampler)
    curve_bodies = train_bodies[:MORPH_CURVE_BODIES]
    holder = {}

    def evaluate(model):
        env = holder.setdefault("env", make_env(SCENARIOS["flat"], observe_morphology=True))
        return float(np.mean([episode_return(model, env, {"morphology": b}) for b in curve_bodies]))

    curve, model, _ = train("ppo", SCENARIOS["flat"], 0, args.morph_steps, args.ppo_eval_every, args.quick,
                            env_extra=extra, evaluate=evaluate)
    curve.to_csv(args.out / "runs" / "ppo-morphology_flat_s0.csv", index=False)
    if args.models:
        model.save(args.models / "ppo-morphology_flat_s0")
    env = holder["env"]
    rows = []
    for name in ("test", "train"):
        for r, body in zip(body_set_rows(name), body_set(name)):
            if args.quick and int(r["body"]) >= 3:
                continue
            rows.append(dict(set=name, body=int(r["body"]), walks=r["walks"] == "True",
                             built_in_return=float(r["flat_return"]),
                             policy_return=episode_return(model, env, {"morphology": body})))
    pd.DataFrame(rows).to_csv(args.out / "morphology.csv", index=False)
    print(f"morphology-conditioned PPO: evaluated on {len(rows)} bodies", flush=True)


# ---------------------------------------------------------------------------------------------- report
def report(args) -> str:
    from provenance import header

    runs = args.out / "runs"
    built_in = {s: episode_return(None, make_env(SCENARIOS[s])) for s in SCENARIOS}
    curves, finals = [], []
    for path in sorted(runs.glob("*.csv")):
        algo, scen, seed = path.stem.split("_")
        c = pd.read_csv(path).assign(algo=algo, scenario=scen, seed=int(seed[1:]))
        curves.append(c)
        if algo in ALGOS:
            last, at3q = c.eval_return.iloc[-1], np.interp(0.75 * c.steps.iloc[-1], c.steps, c.eval_return)
            finals.append(dict(algo=algo, scenario=scen, seed=int(seed[1:]), steps=int(c.steps.iloc[-1]),
                               final_return=last, built_in_return=built_in[scen],
                               improvement=last - built_in[scen], change_last_quarter=last - at3q))
    if not finals:
        raise SystemExit(f"no finished runs in {runs}")
    curves = pd.concat(curves)[["algo", "scenario", "seed", "steps", "eval_return"]]
    curves.to_csv(args.out / "curves.csv", index=False)
    finals = pd.DataFrame(finals)
    finals.to_csv(args.out / "final_returns.csv", index=False)

    rows = []
    for (algo, scen), g in finals.groupby(["algo", "scenario"]):
        lo, hi = bootstrap_ci([g.improvement.to_numpy()])
        rows.append(dict(algo=algo, scenario=scen, runs=len(g), steps=int(g.steps.max()),
                         built_in_return=built_in[scen], iqm_return=iqm(g.final_return) ,
                         iqm_improvement=iqm(g.improvement), ci95_low=lo, ci95_high=hi,
                         runs_above_built_in=int((g.improvement > 0).sum()),
                         iqm_change_last_quarter=iqm(g.change_last_quarter)))
    for algo, g in finals.groupby("algo"):
        tasks = [t.improvement.to_numpy() for _, t in g.groupby("scenario")]
        if len(tasks) > 1:
            lo, hi = bootstrap_ci(tasks)
            rows.append(dict(algo=algo, scenario="all (stratified)", runs=len(g), steps=int(g.steps.max()),
                             iqm_improvement=iqm(np.concatenate(tasks)), ci95_low=lo, ci95_high=hi,
                             runs_above_built_in=int((g.improvement > 0).sum())))
    summary = pd.DataFrame(rows)
    summary.to_csv(args.out / "summary.csv", index=False)
    _figure(curves, built_in, args.out / "curves.png")

    import sys

    made_by = [sys.argv[0]] + [a for a in sys.argv[1:] if a != "--report-only"]  # the command of the runs
    lines = ["# RL baselines: residual PPO and SAC against the built-in gait", "", header(made_by), ""]
    budget = [f"{a.upper()} {args.ppo_steps if a == 'ppo' else args.sac_steps}" for a in args.algos]
    if args.morph_steps:
        budget.append(f"the morphology-conditioned PPO {args.morph_steps}")
    lines += [f"Budget: {', '.join(budget)} environment steps per run (one measured cycle per episode, "
              f"{make_env(SCENARIOS['flat']).unwrapped.episode_steps} steps); one core.  Scores: a run's final return "
              "minus the built-in gait's on the same scenario (> 0: the learned policy walks better than the built-in "
              "gait).  "
              "`iqm_change_last_quarter`: the IQM of each run's change of return over the last quarter of its "
              "budget (near 0: the curve has flattened).", "",
              _markdown(summary), "", "![Evaluation returns of every run](curves.png)", ""]
    missing = [f"{a} {s} seed {k}" for a in args.algos for s in args.scenarios for k in range(args.seeds)
               if not (runs / f"{a}_{s}_s{k}.csv").exists()]
    if args.morph_steps and not (args.out / "morphology.csv").exists():
        missing.append("the morphology-conditioned PPO")
    if missing:
        lines += [f"Not run within this budget: {', '.join(missing)}.  `python benchmarks/rl_baselines.py` runs them "
                  "(the finished runs are kept) and reports all.", ""]
    morph = args.out / "morphology.csv"
    if morph.exists():
        m = pd.read_csv(morph)
        m["improvement"] = m.policy_return - m.built_in_return
        rows = []
        for (name, walking), g in [((n, w), g) for n, g0 in m.groupby("set") for w, g in
                                   (("all", g0), ("walking", g0[g0.walks]))]:
            if len(g):
                lo, hi = bootstrap_ci([g.improvement.to_numpy()])
                rows.append({"bodies": f"{name} ({walking})", "n": len(g),
                             "mean_built_in_return": g.built_in_return.mean(),
                             "mean_policy_return": g.policy_return.mean(), "iqm_improvement": iqm(g.improvement),
                             "ci95_low": lo, "ci95_high": hi, "bodies_improved": int((g.improvement > 0).sum())})
        lines += ["## Morphology-conditioned PPO (Flat, trained on the train bodies)", "",
                  "IQM and interval over bodies (one policy, one seed).", "", _markdown(pd.DataFrame(rows)), ""]
    text = "\n".join(lines)
    (args.out / "report.md").write_text(text)
    return text


def _markdown(df: pd.DataFrame) -> str:
    cols = list(df.columns)
    out = ["| " + " | ".join(cols) + " |", "|" + "---|" * len(cols)]
    for _, r in df.iterrows():
        out.append("| " + " | ".join(f"{v:.4f}" if isinstance(v, float) else ("" if v is None else str(v))
                                     for v in (r[c] for c in cols)) + " |")
    return "\n".join(out).replace("| nan ", "|  ")


def _figure(curves: pd.DataFrame, built_in: dict, path: Path) -> None:
    """One panel per scenario (each algorithm's runs and their mean, the built-in gait's return), and one of the
    morphology-conditioned run (its mean return over the curve's train bodies, and theirs with the built-in gait)."""
    from hexapod_gym.envs.bodies import body_set_rows
    from hexapod_gym.plots import pyplot

    plt = pyplot()
    colours = {"ppo": "C0", "sac": "C2", "ppo-morphology": "C1"}
    panels = [s for s in SCENARIOS if s in set(curves.scenario[curves.algo.isin(ALGOS)])]
    morph = curves[~curves.algo.isin(ALGOS)]
    n = len(panels) + (len(morph) > 0)
    fig, axes = plt.subplots(1, n, figsize=(5.5 * n, 4), dpi=110, squeeze=False)
    for ax, scen in zip(axes[0], panels + ["morphology"] * (len(morph) > 0)):
        shown = morph if scen == "morphology" else curves[(curves.scenario == scen) & curves.algo.isin(ALGOS)]
        for algo, g in shown.groupby("algo"):
            for _, run in g.groupby("seed"):
                ax.plot(run.steps, run.eval_return, color=colours[algo], alpha=0.25, lw=0.8)
            grid = np.linspace(0, g.steps.max(), 50)
            mean = np.mean([np.interp(grid, r.steps, r.eval_return) for _, r in g.groupby("seed")], axis=0)
            ax.plot(grid, mean, color=colours[algo], lw=2, label=f"{algo.upper()} ({g.seed.nunique()} seeds, mean)")
        if scen == "morphology":
            ref = np.mean([float(r["flat_return"]) for r in body_set_rows("train")[:MORPH_CURVE_BODIES]])
            ax.axhline(ref, color="k", ls="--", label=f"built-in gait ({ref:.2f})")
            ax.set_title(f"flat, morphology-conditioned: mean of train bodies 0–{MORPH_CURVE_BODIES - 1}")
        else:
            ax.axhline(built_in[scen], color="k", ls="--", label=f"built-in gait ({built_in[scen]:.2f})")
            ax.set_title(scen)
        ax.set_xlabel("environment steps (10 ms each)")
        ax.set_ylabel("evaluation return = −fitness")
        ax.grid(alpha=0.3)
        ax.legend(fontsize=8)
    fig.tight_layout()
    fig.savefig(path)
    plt.close(fig)


def main(argv=None) -> str:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, default=OUT)
    ap.add_argument("--models", type=Path, default=None, help="save every trained model here (SB3 .zip)")
    ap.add_argument("--seeds", type=int, default=5)
    ap.add_argument("--algos", nargs="+", choices=ALGOS, default=list(ALGOS))
    ap.add_argument("--scenarios", nargs="+", choices=list(SCENARIOS), default=list(SCENARIOS))
    ap.add_argument("--ppo-steps", type=int, default=PPO_STEPS)
    ap.add_argument("--sac-steps", type=int, default=24_500)
    ap.add_argument("--morph-steps", type=int, default=409_600, help="0: no morphology-conditioned run")
    ap.add_argument("--ppo-eval-every", type=int, default=8192)
    ap.add_argument("--sac-eval-every", type=int, default=1225)
    ap.add_argument("--fresh", action="store_true", help="run again the runs already finished")
    ap.add_argument("--report-only", action="store_true")
    ap.add_argument("--quick", action="store_true", help="two seeds of a few hundred steps (checks the pipeline)")
    args = ap.parse_args(argv)
    for name in ("seeds", "ppo_steps", "sac_steps", "ppo_eval_every", "sac_eval_every"):
        if getattr(args, name) < 1:
            ap.error(f"--{name.replace('_', '-')} must be an integer in [1, inf), got {getattr(args, name)}")
    if args.morph_steps < 0:
        ap.error(f"--morph-steps must be an integer in [0, inf), got {args.morph_steps}")
    if args.quick:
        args.seeds, args.ppo_steps, args.sac_steps, args.morph_steps = 2, 256, 150, 256
        args.ppo_eval_every, args.sac_eval_every = 128, 100
    if args.models:
        args.models.mkdir(parents=True, exist_ok=True)
    if not args.report_only:
        run_set(args)
    text = report(args)
    print(text)
    return text


if __name__ == "__main__":
    main()
