"""Pictures and videos of a morphology walking a scenario (offscreen; ``MUJOCO_GL=egl`` on headless Linux)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from .envs.szabadka import SzabadkaEnv
from .morphology import Morphology
from .scenario import Scenario

__all__ = ["walk_frames", "snapshot", "save_video", "save_picture"]


def _env(morphology, scenario, width, height, measured_cycles):
    return SzabadkaEnv(slope_deg=scenario.slope_deg, payload_kg=scenario.payload_kg, friction=scenario.friction,
                       gait=scenario.gait, morphology=Morphology.coerce(morphology), measured_cycles=measured_cycles,
                       render_mode="rgb_array", width=width, height=height, trace_in_info=False, reward="dense")


def walk_frames(morphology=None, scenario: Scenario = Scenario(), *, width: int = 640, height: int = 480,
                fps: int = 25, measured_cycles: int = 1, seconds: float | None = None) -> list[np.ndarray]:
    """RGB frames of the built-in gait, every ``100/fps`` control steps, from the tracking camera.

    The whole protocol (settle, warm-up, ``measured_cycles``) unless ``seconds`` cuts it short.
    """
    if not (1 <= fps <= 100):
        raise ValueError(f"fps must be in [1, 100], got {fps}")
    env = _env(morphology, scenario, width, height, measured_cycles)
    try:
        env.reset(seed=0)
        every = max(1, round(100 / fps))
        limit = None if seconds is None else int(round(seconds * 100))
        zero = np.zeros(24, dtype=np.float32)
        frames, k = [env.render()], 0
        while True:
            _, _, term, trunc, _ = env.step(zero)
            k += 1
            if k % every == 0:
                frames.append(env.render())
            if term or trunc or (limit is not None and k >= limit):
                return frames
    finally:
        env.close()


def snapshot(morphology=None, scenario: Scenario = Scenario(), *, width: int = 640, height: int = 480,
             at_s: float = 1.0) -> np.ndarray:
    """One frame ``at_s`` seconds into the episode (settled, mid-stride)."""
    env = _env(morphology, scenario, width, height, 1)
    try:
        env.reset(seed=0)
        zero = np.zeros(24, dtype=np.float32)
        for _ in range(int(round(at_s * 100))):
            _, _, term, trunc, _ = env.step(zero)
            if term or trunc:
                break
        return env.render()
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
