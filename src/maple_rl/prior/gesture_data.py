"""The static hand-gesture recordings (Leap Motion, 57 features a frame, eight classes; see its README)."""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maple_rl.errors import UserError

# Label index -> gesture name, in the order the data's README gives.
GESTURE_NAMES = ("grab", "pinch", "point", "two", "three", "four", "five", "thumbsup")
NUM_FEATURES = 57
DATA_FILE_NAME = "common_gestures.npz"


@dataclass(frozen=True)
class GestureDataset:
    """Train/test feature frames (N x 57, float32) with integer labels indexing `class_names`."""

    X_train: np.ndarray
    y_train: np.ndarray
    X_test: np.ndarray
    y_test: np.ndarray
    class_names: tuple[str, ...] = GESTURE_NAMES

    def test_frames_of(self, gesture: str) -> np.ndarray:
        """All held-out frames of one gesture."""
        return self.X_test[self.y_test == self.class_names.index(gesture)]


def load_gesture_data(path: str | Path) -> GestureDataset:
    """Load `common_gestures.npz` from a file path or from the directory that holds it."""
    path = Path(path).expanduser()
    if path.is_dir():
        path = path / DATA_FILE_NAME
    if not path.is_file():
        raise UserError(f"gesture data {path} does not exist; pass --data DIR_OR_FILE ({DATA_FILE_NAME})")
    with np.load(path) as arrays:
        missing = [key for key in ("X_train", "y_train", "X_test", "y_test") if key not in arrays]
        if missing:
            raise UserError(f"gesture data {path} lacks the arrays {missing}")
        data = {key: arrays[key] for key in ("X_train", "y_train", "X_test", "y_test")}
    for split in ("train", "test"):
        frames = data[f"X_{split}"]
        if frames.ndim != 2 or frames.shape[1] != NUM_FEATURES:
            raise UserError(f"gesture data {path}: X_{split} must be N x {NUM_FEATURES}, got {frames.shape}")
    return GestureDataset(
        X_train=data["X_train"].astype(np.float32),
        y_train=data["y_train"].astype(np.int64),
        X_test=data["X_test"].astype(np.float32),
        y_test=data["y_test"].astype(np.int64),
    )
