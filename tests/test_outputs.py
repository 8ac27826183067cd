"""What the commands and figures show: footers, marks, figure ranges and framing, progress on stderr."""

import dataclasses
import os

import mujoco
import numpy as np
import pytest

from hexapod_gym import Morphology
from hexapod_gym.app.cli import main


def test_evaluate_footer_is_the_initial_structure_on_the_evaluated_set(capsys):
    assert main(["evaluate", "--scenario", "slope_deg=0,weight=2.5", "--cycles", "1"]) == 0
    out = capsys.readouterr().out
    assert "initial structure on this set: 7.5" in out  # 3 per scenario (Eq. 12) × weight 2.5
    assert main(["evaluate", "--scenario", "flat", "--cycles", "1"]) == 0
    assert "initial structure on this set: 3" in capsys.readouterr().out


def test_a_floored_energy_and_a_penalty_are_marked(monkeypatch, capsys):
    import sys

    ev = sys.modules["hexapod_gym.evaluate"]  # the module (the package exports its function by the same name)
    real = ev.evaluate

    def stuck(*args, **kwargs):  # the same result, but the robot has not moved and is flagged no_progress
        res = real(*args, **kwargs)
        name = res.scenarios[0].name
        res.objectives[name] = dataclasses.replace(res.objectives[name], displacement=0.0, no_progress=True)
        res.fitness[name] = 20.0
        return res

    monkeypatch.setattr(ev, "evaluate", stuck)
    assert main(["evaluate", "--scenario", "flat", "--cycles", "1"]) == 0
    out = capsys.readouterr().out
    row = next(line for line in out.splitlines() if line.strip().startswith("flat"))
    assert "*" in row and "20†" in row
    assert "*: moved less than 1 mm; the energy is E over that floor" in out and "†: a penalty" in out


def test_parameters_figure_shows_every_value_and_says_which_initial_ones_are_outside():
    from hexapod_gym.morphology import PARAMETERS
    from hexapod_gym.plots import parameters_figure

    fig = parameters_figure(Morphology().to_dict())
    ax = fig.axes[0]
    lo, hi = ax.get_xlim()
    units = [(p.initial - p.lower) / (p.upper - p.lower) for p in PARAMETERS]
    assert lo < min(units) and max(units) < hi  # the initial outer_trajectory_y_offset (2 box widths) included
    outside = Morphology().outside_search_limits()
    assert f"{len(outside)} initial values lie outside the search box: {', '.join(outside)}" in ax.get_title()
    far = parameters_figure(Morphology(body_height=5.0).to_dict())  # 98 box widths out: an arrow and its value
    assert any(t.get_text() == "5 m" for t in far.axes[0].texts)


@pytest.mark.parametrize("values", [{}, {"outer_leg_y_distance": 0.3, "inner_leg_y_distance": 0.3}])
def test_pictures_are_framed_to_the_robot(values):
    from hexapod_gym.render import framing_camera
    from hexapod_gym.simulation import Simulation

    sim = Simulation(Morphology(**values))
    width, height = 160, 120
    with mujoco.Renderer(sim.model, height, width) as r:
        r.enable_segmentation_rendering()
        r.update_scene(sim.data, camera=framing_camera(sim.model, sim.data, width, height))
        seg = r.render()[..., 0]
    robot = np.isin(seg, np.flatnonzero(sim.model.geom_bodyid != 0))
    rows, cols = np.flatnonzero(robot.any(axis=1)), np.flatnonzero(robot.any(axis=0))
    span = max((cols[-1] - cols[0] + 1) / width, (rows[-1] - rows[0] + 1) / height)
    assert span > 0.6  # the robot fills the picture (a fixed camera: 0.42; framed: 0.66 or more) ...
    assert cols[0] > 0 and rows[0] > 0 and cols[-1] < width - 1 and rows[-1] < height - 1  # ... and is not cut


def test_render_and_validate_show_progress_on_stderr(tmp_path, capsys):
    from hexapod_gym.scenario import Scenario
    from hexapod_gym.validation import validate

    assert main(["render", "--out", str(tmp_path / "w.gif"), "--seconds", "0.2", "--width", "32", "--height",
                 "24"]) == 0
    captured = capsys.readouterr()
    assert "render:" in captured.err and "frame" in captured.err and "written" in captured.out
    validate(None, scenarios=[Scenario()], settings=__import__("hexapod_gym").EvaluationSettings(measured_cycles=1),
             progress=True)
    assert "validate" in capsys.readouterr().err


def test_importing_the_package_leaves_the_environment_alone_and_rendering_still_works_headless(tmp_path):
    """No display, no MUJOCO_GL: the import sets nothing; a snapshot and an env's rgb_array frame render (EGL,
    chosen where rendering starts)."""
    import subprocess
    import sys

    code = ("import os, numpy as np, gymnasium as gym, hexapod_gym\n"
            "assert 'MUJOCO_GL' not in os.environ, os.environ.get('MUJOCO_GL')\n"
            "from hexapod_gym.render import snapshot\n"
            "frame = snapshot(width=64, height=48, at_s=0.0)\n"
            "assert frame.shape == (48, 64, 3) and frame.std() > 0\n"
            "assert os.environ['MUJOCO_GL'] == 'egl'\n"
            "env = gym.make('Szabadka3-Flat-v0', render_mode='rgb_array', width=64, height=48)\n"
            "env.reset(seed=0)\n"
            "assert env.render().std() > 0\n"
            "print('ok')\n")
    env = {k: v for k, v in os.environ.items() if k not in ("MUJOCO_GL", "DISPLAY", "WAYLAND_DISPLAY")}
    done = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=300)
    assert done.returncode == 0 and done.stdout.strip() == "ok", done.stderr[-2000:]
