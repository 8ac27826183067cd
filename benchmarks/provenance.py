"""The provenance block every benchmark report starts with: when, on what, how fast this host steps MuJoCo, and
the command that made it.

Hosts differ by up to 4× in raw MuJoCo speed, so a report that quotes a time also quotes the host's raw rate: the
raw ``mj_step`` rate of the initial structure walking its flat-ground gait (``mj_step`` with each control period's
set-point held, no Python in between), the median of ``repeats`` runs.  A time divided by it carries to another host.
"""

from __future__ import annotations

import datetime
import os
import platform
import shlex
import statistics
import subprocess
import sys
import time

import mujoco


def raw_step_rate(repeats: int = 3) -> float:
    """Raw ``mj_step`` steps per second of the initial structure on flat ground, one core (median of ``repeats``)."""
    from hexapod_gym.morphology import Morphology
    from hexapod_gym.scenario import Scenario
    from hexapod_gym.simulation import Simulation

    sim = Simulation(Morphology(), Scenario())
    m, d, ns = sim.model, sim.data, sim.constants.simulation.substeps
    rates = []
    for _ in range(repeats):
        sim.reset()
        t = time.perf_counter()
        for u in sim.ctrl_plan:
            d.ctrl[:] = u
            mujoco.mj_step(m, d, ns)
        rates.append(len(sim.ctrl_plan) * ns / (time.perf_counter() - t))
    return statistics.median(rates)


REPOSITORY = os.path.dirname(os.path.dirname(os.path.abspath(__file__)))


def shown_path(arg: str) -> str:
    """A command-line argument as a report shows it: a path in the repository relative to it, a path elsewhere on
    this host as ``.../`` and its last part (a scratch directory's place means nothing on another host)."""
    if not os.path.isabs(arg):
        return arg
    if os.path.commonpath([REPOSITORY, arg]) == REPOSITORY:
        return os.path.relpath(arg, REPOSITORY)
    parts = arg.rstrip("/").split("/")
    return ".../" + "/".join(parts[-3:] if parts[-2:-1] == ["bin"] else parts[-1:])


def checkout_run(checkout, argv: list[str], python: str = sys.executable) -> tuple[str, str]:
    """Run ``python argv`` in a fresh interpreter with ``checkout`` (a checkout of the package) first on its path and
    this folder after it: (its standard output, the checkout's short commit or ``"not a git checkout"``)."""
    env = {**os.environ, "PYTHONPATH": os.pathsep.join([str(checkout), os.path.dirname(os.path.abspath(__file__))])}
    done = subprocess.run([python, *argv], env=env, capture_output=True, text=True, check=True)
    return done.stdout, commit_of(checkout)


def commit_of(path) -> str:
    """The short commit of the git checkout at ``path``, or ``"not a git checkout"``."""
    out = subprocess.run(["git", "-C", str(path), "rev-parse", "--short", "HEAD"], capture_output=True, text=True)
    return out.stdout.strip() or "not a git checkout"


def header(argv: list[str] | None = None, *, rate: float | None = None) -> str:
    """Markdown lines: date (UTC), MuJoCo and Python versions, cores, the raw step rate and the command."""
    argv = sys.argv if argv is None else argv
    cmd = "python " + " ".join(shlex.quote(shown_path(a)) for a in [os.path.relpath(argv[0])] + list(argv[1:]))
    rate = raw_step_rate() if rate is None else rate
    now = datetime.datetime.now(datetime.UTC).strftime("%Y-%m-%d %H:%M UTC")
    return (f"- made: {now}, MuJoCo {mujoco.__version__}, Python {platform.python_version()}, "
            f"{os.cpu_count()} cores\n"
            f"- this host's raw `mj_step` rate: {rate / 1e3:.1f} k steps/s (initial structure, flat ground, one core)\n"
            f"- command: `{cmd}`\n")
