"""A picture of a task's initial scene, from one of its cameras (for `maple-rl render` and docs)."""

from __future__ import annotations

from pathlib import Path

import imageio.v3 as iio
import numpy as np

from maple_rl.errors import UserError
from maple_rl.sim.registry import TASKS, make


def initial_scene(
    task: str, clutter: str = "none", seed: int = 0, camera: str = "frontview", size: int = 256
) -> np.ndarray:
    """The RGB frame (size x size x 3, uint8) of `task`'s scene right after `reset(seed)`."""
    if not 16 <= size <= 4096:
        raise UserError(f"image size must be between 16 and 4096 pixels, got {size}")
    if task not in TASKS:
        raise UserError(f"task {task!r} has no simulated scene; tasks with one: {', '.join(sorted(TASKS))}")
    env = make(task, clutter=clutter, render=True, camera=camera, image_size=size)
    try:
        cameras = list(env.sim_env.sim.model.camera_names)
        if camera not in cameras:
            raise UserError(f"unknown camera {camera!r}; valid: {', '.join(cameras)}")
        env.reset(seed=seed)
        return np.ascontiguousarray(env.render())
    finally:
        env.close()


def png_path(path: str | Path) -> Path:
    """`path` as a Path, checked to name a PNG file."""
    path = Path(path)
    if path.suffix.lower() != ".png":
        raise UserError(f"output file must end in .png, got {str(path)!r}")
    return path


def write_png(image: np.ndarray, path: str | Path) -> Path:
    """Write an RGB frame as a PNG file (parent folders are created)."""
    path = png_path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, image)
    return path
