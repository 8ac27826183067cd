"""Pictures and videos of a morphology walking a scenario (offscreen; ``MUJOCO_GL=egl`` on headless Linux)."""

from __future__ import annotations

import math
from pathlib import Path

import numpy as np

from .constants import DEFAULT_CONSTANTS
from .envs.szabadka import SzabadkaEnv
from .headless import use_headless_gl
from .morphology import Morphology
from .scenario import Scenario

__all__ = ["walk_frames", "snapshot", "save_video", "save_picture", "VIDEO_FPS", "framing_camera"]

#: Frames are taken at control steps, so a video's frame rate divides the control rate.
CONTROL_RATE_HZ = int(round(DEFAULT_CONSTANTS.simulation.control_rate_hz))
#: The frame rates a video can have (a frame every k control steps).
VIDEO_FPS = tuple(f for f in range(1, CONTROL_RATE_HZ + 1) if CONTROL_RATE_HZ % f == 0)


def _env(morphology, scenario, width, height, measured_cycles, settings=None):
    return SzabadkaEnv(slope_deg=scenario.slope_deg, payload_kg=scenario.payload_kg, friction=scenario.friction,
                       gait=scenario.gait, morphology=Morphology.coerce(morphology), measured_cycles=measured_cycles,
                       settings=settings,
                       render_mode="rgb_array", width=width, height=height, trace_in_info=False, reward="dense")


def _check_time(name: str, value, env) -> None:
    """``value`` [s] must lie within the episode (settle, warm-up and measured cycles)."""
    end = env.unwrapped.simulation.plan.n_samples / CONTROL_RATE_HZ
    if value is not None and value > end + 1e-9:
        raise ValueError(f"{name} = {value:g} s is past the end of the episode; valid: up to {end:g} s")


def walk_frames(morphology=None, scenario: Scenario = Scenario(), *, width: int = 640, height: int = 480,
                fps: int = 25, measured_cycles: int = 1, seconds: float | None = None,
                progress: bool = False, settings=None) -> list[np.ndarray]:
    """RGB frames of the built-in gait, every ``100/fps`` control steps, from the tracking camera.

    One evaluation's episode (settle, one warm-up cycle, ``measured_cycles`` measured cycles) unless
    ``seconds`` cuts it short.  ``progress``: a tqdm bar on stderr over the frames.  ``settings``: the
    ``EvaluationSettings`` whose constants build the robot (default: the library's).
    """
    if isinstance(fps, bool) or not isinstance(fps, int) or fps < 1 or CONTROL_RATE_HZ % fps:
        raise ValueError(f"fps must divide the {CONTROL_RATE_HZ} Hz control rate (frames are control steps), "
                         f"one of {', '.join(map(str, VIDEO_FPS))}; got {fps!r}")
    if seconds is not None and not (isinstance(seconds, (int, float)) and math.isfinite(seconds) and seconds > 0):
        raise ValueError(f"seconds must be a positive number, got {seconds!r}")
    env = _env(morphology, scenario, width, height, measured_cycles, settings)
    try:
        env.reset(seed=0)
        _check_time("seconds", seconds, env)
        every = CONTROL_RATE_HZ // fps
        n_steps = env.unwrapped.simulation.plan.n_samples
        limit = n_steps if seconds is None else min(n_steps, int(round(seconds * CONTROL_RATE_HZ)))
        zero = np.zeros(24, dtype=np.float32)
        from tqdm.auto import tqdm

        with tqdm(total=1 + limit // every, unit="frame", desc="render", disable=not progress) as bar:
            frames, k = [env.render()], 0
            bar.update(1)
            while True:
                _, _, term, trunc, _ = env.step(zero)
                k += 1
                if k % every == 0:
                    frames.append(env.render())
                    bar.update(1)
                if term or trunc or k >= limit:
                    return frames
    finally:
        env.close()


#: The view direction of the pictures: the tracking camera's (from front-left above, model.py): azimuth and
#: elevation [deg] of MuJoCo's free camera.
PICTURE_AZIMUTH_DEG, PICTURE_ELEVATION_DEG = 123.7, -22.6
#: Share of the picture's smaller side the robot's bounding box may fill (the rest: a margin).
PICTURE_FILL = 0.9


def framing_camera(model, data, width: int, height: int, *, azimuth_deg: float = PICTURE_AZIMUTH_DEG,
                   elevation_deg: float = PICTURE_ELEVATION_DEG):
    """A free ``MjvCamera`` whose view holds the whole robot and little else.

    The robot's extent is the corners of its visible geoms' boxes (the ground excluded), so the distance follows
    the body width and the leg span: the nearest distance at which every corner lies inside both fields of view
    with ``PICTURE_FILL`` of each.
    """
    import mujoco

    # every visible robot geom's box (its local axis-aligned box, placed by its pose); the ground excluded
    robot = np.flatnonzero((model.geom_bodyid != 0) & (model.geom_rgba[:, 3] > 0) & (model.geom_group < 3))
    signs = np.array([[x, y, z] for x in (-1, 1) for y in (-1, 1) for z in (-1, 1)], dtype=float)
    aabb = model.geom_aabb[robot]  # (n, 6): centre, half-sizes in the geom's frame
    local = aabb[:, None, :3] + signs[None] * aabb[:, None, 3:]
    points = np.einsum("gij,gkj->gki", data.geom_xmat[robot].reshape(-1, 3, 3), local) + data.geom_xpos[robot][:, None]
    points = points.reshape(-1, 3)
    lo, hi = points.min(axis=0), points.max(axis=0)
    lookat = (lo + hi) / 2
    az, el = math.radians(azimuth_deg), math.radians(elevation_deg)
    forward = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    half_v = math.radians(model.vis.global_.fovy) / 2
    half_h = math.atan(math.tan(half_v) * width / height)
    corners = points - lookat
    depth = corners @ forward  # along the view, from the look-at point
    need = np.maximum(np.abs(corners @ right) / (math.tan(half_h) * PICTURE_FILL),
                      np.abs(corners @ up) / (math.tan(half_v) * PICTURE_FILL)) - depth
    cam = mujoco.MjvCamera()
    cam.type = mujoco.mjtCamera.mjCAMERA_FREE
    cam.lookat[:] = lookat
    cam.distance = float(need.max())
    cam.azimuth, cam.elevation = azimuth_deg, elevation_deg
    return cam


def snapshot(morphology=None, scenario: Scenario = Scenario(), *, width: int = 640, height: int = 480,
             at_s: float = 1.0, fit: bool = True, settings=None) -> np.ndarray:
    """One frame ``at_s`` seconds into the episode (settled, mid-stride).

    ``fit``: framed to the robot (:func:`framing_camera`: the robot fills the picture whatever its size);
    otherwise the env's tracking camera, at its fixed offset.  ``settings``: as :func:`walk_frames`.
    """
    if not (isinstance(at_s, (int, float)) and math.isfinite(at_s) and at_s >= 0):
        raise ValueError(f"at_s must be a time ≥ 0 s, got {at_s!r}")
    env = _env(morphology, scenario, width, height, 1, settings)
    try:
        env.reset(seed=0)
        _check_time("at_s", at_s, env)
        zero = np.zeros(24, dtype=np.float32)
        for _ in range(int(round(at_s * CONTROL_RATE_HZ))):
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                break
        if not fit:
            return env.render()
        import mujoco

        use_headless_gl()
        model, data = env.unwrapped.model, env.unwrapped.data
        with mujoco.Renderer(model, height, width) as renderer:
            renderer.update_scene(data, camera=framing_camera(model, data, width, height))
            return renderer.render().copy()
    finally:
        env.close()


def save_video(path, frames, fps: int = 25) -> Path:
    import imageio.v3 as iio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    if path.suffix.lower() == ".gif":
        iio.imwrite(path, np.stack(frames), duration=1000 / fps, loop=0)
    else:
        iio.imwrite(path, np.stack(frames), fps=fps, codec="libx264", macro_block_size=1)
    return path


def save_picture(path, frame) -> Path:
    import imageio.v3 as iio

    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, frame)
    return path
