"""The gesture recogniser as a mapping f: Z -> O_p: demonstration frames -> held gestures -> primitives."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from maple_rl.errors import UserError
from maple_rl.prior.demonstration_file import load_demonstration
from maple_rl.prior.gesture_table import load_gesture_table
from maple_rl.prior.segmentation import segment_predictions
from maple_rl.prior.sequence import DirectMapping, PrimitiveSequence

if TYPE_CHECKING:  # the classifier module imports torch; keep `maple_rl.prior` itself numpy-only
    from maple_rl.prior.gesture_classifier import GestureClassifier

DEFAULT_MIN_FRAMES = 3  # with 20 frames a step, 3 keeps >= 97 % exact recovery at 30 % noise


class GestureMapping:
    """Label each frame, keep the gestures held >= `min_frames` frames, map them through the table."""

    def __init__(
        self,
        classifier: GestureClassifier,
        primitive_names: Sequence[str],
        table: dict[str, str | None] | None = None,
        min_frames: int = DEFAULT_MIN_FRAMES,
    ) -> None:
        self.classifier = classifier
        self.table = load_gesture_table() if table is None else table
        self.min_frames = min_frames
        self.words = DirectMapping(primitive_names)

    def recognise(self, frames: np.ndarray) -> list[str]:
        """The gestures held in a stream of frames, one per step."""
        labels = self.classifier.predict_names(frames)
        return [segment.label for segment in segment_predictions(labels, self.min_frames)]

    def __call__(self, description: np.ndarray | str | Path) -> PrimitiveSequence:
        """Map a demonstration (T x 57 frames, or a .npz/.npy demonstration file) to a primitive sequence."""
        frames = (
            description if isinstance(description, np.ndarray) else load_demonstration(description).frames
        )
        gestures = self.recognise(frames)
        words = [self.table[gesture] for gesture in gestures if self.table.get(gesture) is not None]
        if not words:
            raise UserError(
                f"no gesture that stands for a primitive was held for {self.min_frames} frames "
                f"(recognised: {gestures or 'nothing'})"
            )
        return self.words(words)


def sequence_from_gesture_file(
    path: str | Path,
    primitive_names: Sequence[str],
    model_path: str | Path | None = None,
    table_path: str | Path | None = None,
    min_frames: int | None = None,
) -> PrimitiveSequence:
    """Recognise a gesture demonstration file with the saved classifier (default: the user cache)."""
    from maple_rl.prior.gesture_classifier import DEFAULT_MODEL_PATH, GestureClassifier

    demonstration = load_demonstration(path)
    classifier = GestureClassifier.load(model_path or DEFAULT_MODEL_PATH)
    min_frames = min_frames or demonstration.min_frames or DEFAULT_MIN_FRAMES
    mapping = GestureMapping(classifier, primitive_names, load_gesture_table(table_path), min_frames)
    return mapping(demonstration.frames)
