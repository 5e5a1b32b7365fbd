"""Rollout videos: one frame per control step, captioned with the primitive being executed.

As in MAPLE's videos, the caption turns green once the task is solved.
"""

from __future__ import annotations

from pathlib import Path

import imageio.v2 as imageio
import numpy as np
from PIL import Image, ImageDraw, ImageFont

SOLVED = (40, 200, 60)
RUNNING = (255, 255, 255)


def caption_frame(frame: np.ndarray, text: str, solved: bool) -> np.ndarray:
    """`frame` (H, W, 3 uint8) with `text` on a dark band at the top, green when `solved`."""
    image = Image.fromarray(np.ascontiguousarray(frame))
    draw = ImageDraw.Draw(image)
    size = max(10, image.height // 18)
    font = ImageFont.load_default(size=size)
    draw.rectangle([0, 0, image.width, int(size * 1.6)], fill=(0, 0, 0))
    draw.text((int(size * 0.4), int(size * 0.25)), text, fill=SOLVED if solved else RUNNING, font=font)
    return np.asarray(image)


class VideoWriter:
    """Collects captioned frames and writes them as an mp4 (H.264 through imageio-ffmpeg)."""

    def __init__(self, path: str | Path, fps: int = 10) -> None:
        self.path = Path(path)
        self.path.parent.mkdir(parents=True, exist_ok=True)
        self._writer = imageio.get_writer(self.path, fps=fps, codec="libx264", macro_block_size=1)
        self.frames = 0

    def add(self, frame: np.ndarray, text: str, solved: bool) -> None:
        """Append one captioned frame."""
        self._writer.append_data(caption_frame(frame, text, solved))
        self.frames += 1

    def close(self) -> None:
        """Finish the file."""
        self._writer.close()
