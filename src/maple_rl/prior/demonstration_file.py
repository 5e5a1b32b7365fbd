"""The gesture demonstration file: a stream of 57-feature frames, as .npz (or a bare .npy array).

.npz keys: `frames` (T x 57 float32, required), `min_frames` (int, optional: the segmentation threshold
the recorder suggests), `reference` (primitive names, optional: what the demonstrator meant).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maple_rl.errors import UserError
from maple_rl.prior.gesture_data import NUM_FEATURES

DEMONSTRATION_SUFFIXES = (".npz", ".npy")


@dataclass(frozen=True)
class Demonstration:
    """Feature frames of one demonstration, with the optional hints stored beside them."""

    frames: np.ndarray
    min_frames: int | None = None
    reference: tuple[str, ...] | None = None


def save_demonstration(
    path: str | Path,
    frames: np.ndarray,
    min_frames: int | None = None,
    reference: Sequence[str] | None = None,
) -> Path:
    """Write a demonstration .npz file (see the module docstring for its keys)."""
    path = Path(path).expanduser()
    if path.suffix.lower() != ".npz":
        raise UserError(f"a demonstration file is written as .npz, got {path}")
    arrays: dict[str, np.ndarray] = {"frames": _checked_frames(frames, path)}
    if min_frames is not None:
        arrays["min_frames"] = np.array(min_frames, dtype=np.int64)
    if reference is not None:
        arrays["reference"] = np.array(list(reference), dtype=str)
    path.parent.mkdir(parents=True, exist_ok=True)
    np.savez(path, **arrays)
    return path


def load_demonstration(path: str | Path) -> Demonstration:
    """Read a demonstration from .npz (keys above) or .npy (the frames alone)."""
    path = Path(path).expanduser()
    if path.suffix.lower() not in DEMONSTRATION_SUFFIXES:
        raise UserError(f"a gesture demonstration file ends in .npz or .npy, got {path}")
    if not path.is_file():
        raise UserError(f"gesture demonstration {path} does not exist")
    if path.suffix.lower() == ".npy":
        return Demonstration(_checked_frames(np.load(path), path))
    with np.load(path) as arrays:
        if "frames" not in arrays:
            raise UserError(f"gesture demonstration {path} has no 'frames' array")
        return Demonstration(
            frames=_checked_frames(arrays["frames"], path),
            min_frames=int(arrays["min_frames"]) if "min_frames" in arrays else None,
            reference=tuple(str(name) for name in arrays["reference"]) if "reference" in arrays else None,
        )


def _checked_frames(frames: np.ndarray, path: Path) -> np.ndarray:
    frames = np.asarray(frames, dtype=np.float32)
    if frames.ndim != 2 or frames.shape[1] != NUM_FEATURES or len(frames) == 0:
        raise UserError(
            f"gesture demonstration {path}: frames must be T x {NUM_FEATURES}, got {frames.shape}"
        )
    return frames
