"""The affordance score: how well a primitive's target matches the task's keypoints for it.

Computed once, when the primitive starts (docs/original_code.md#affordance-reward). `maple` is the
original code's dense score with per-axis thresholds; `thesis` is the thesis's eq. 4.1 with the
Euclidean norm.
"""

from __future__ import annotations

import numpy as np

from maple_rl.errors import UserError

FORMULAS = ("maple", "thesis")
TANH_SCALE = 10.0  # the original's aff_tanh_scaling


def affordance_score(
    point: np.ndarray | None,
    keypoints: list[np.ndarray] | None,
    threshold: np.ndarray,
    formula: str = "maple",
) -> tuple[float, bool]:
    """(score in [0, 1], success) of `point` against the keypoints of one primitive.

    `keypoints=None` means the primitive is afforded everywhere (score 1); an empty list means it
    is afforded nowhere (score 0). `point=None` (atomic, release) always scores 1.
    """
    if point is None or keypoints is None:
        return 1.0, True
    if len(keypoints) == 0:
        return 0.0, False
    excess = np.abs(np.asarray(keypoints) - point) - np.asarray(threshold)  # (n, 3)
    if formula == "maple":
        success = bool(np.any(np.all(excess <= 0.0, axis=1)))
        distance = float(np.min(np.sum(np.maximum(excess, 0.0), axis=1)))
        return (1.0 if success else 1.0 - float(np.tanh(TANH_SCALE * distance))), success
    if formula == "thesis":
        tau = float(np.max(threshold))
        gap = float(np.min(np.linalg.norm(np.asarray(keypoints) - point, axis=1))) - tau
        return 1.0 - float(np.tanh(max(gap, 0.0))), gap <= 0.0
    raise UserError(f"unknown affordance formula {formula!r}; valid: {', '.join(FORMULAS)}")
