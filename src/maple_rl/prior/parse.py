"""Which mapping reads a description: gestures for a demonstration file, else the direct word mapping."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from maple_rl.prior.gesture_mapping import sequence_from_gesture_file
from maple_rl.prior.sequence import Description, DirectMapping, PrimitiveSequence


def parse_sequence(description: Description, primitive_names: Sequence[str]) -> PrimitiveSequence:
    """Map a description (words, list, YAML/JSON file, or a .npz/.npy gesture demonstration recognised with
    the saved gesture model) onto the task's primitives."""
    if isinstance(description, str | Path) and str(description).strip().lower().endswith((".npz", ".npy")):
        return sequence_from_gesture_file(description, primitive_names)
    return DirectMapping(primitive_names)(description)
