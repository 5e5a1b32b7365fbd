"""Per-frame gesture predictions -> the gestures a demonstrator held, one per step."""

from __future__ import annotations

from collections.abc import Hashable, Sequence
from dataclasses import dataclass

from maple_rl.errors import UserError


@dataclass(frozen=True)
class Segment:
    """One held gesture: its label and the frames [start, start + length) it spans."""

    label: Hashable
    start: int
    length: int


def segment_predictions(labels: Sequence[Hashable], min_frames: int) -> list[Segment]:
    """Runs held >= `min_frames` frames become segments; shorter flickers are dropped, and same-label
    segments that only a dropped flicker separated merge into one (spanning the flicker)."""
    if min_frames < 1:
        raise UserError(f"min_frames must be >= 1, got {min_frames}")
    runs: list[Segment] = []
    for index, label in enumerate(labels):
        if runs and runs[-1].label == label and runs[-1].start + runs[-1].length == index:
            runs[-1] = Segment(label, runs[-1].start, runs[-1].length + 1)
        else:
            runs.append(Segment(label, index, 1))
    segments: list[Segment] = []
    for run in runs:
        if run.length < min_frames:
            continue
        if segments and segments[-1].label == run.label:
            segments[-1] = Segment(run.label, segments[-1].start, run.start + run.length - segments[-1].start)
        else:
            segments.append(run)
    return segments
