"""Quality of learned primitive sequences: MAPLE's compositionality score, edit distance to a reference.

Compositionality score f_comp (MAPLE, Nasiriany et al. 2022, Sec. V, "task sketches"). The paper's
text was not available to this project; the definition below is our reconstruction, chosen to
reproduce the properties of the published scores (docs/original_code.md#published-figures):
identical primitive-only sketches score 1 (Lift, Door: 1.0); sketches that vary between episodes
score lower even without atomic actions (Nut Assembly: 0.87 with no atomic calls); atomic-heavy
sketches score low (Peg: 0.24).

    sim(a, b) = 1 - lev(a, b) / max(|a|, |b|)    (1 when both are empty)
    f_comp(S) = mean of sim(s_i, s_j) over all pairs i < j of the sketches S

where lev is the Levenshtein distance and every atomic call is a token that matches nothing, not even
another atomic call: atomic actions carry no reusable structure, so each one costs an edit. A single
sketch is compared with itself, which gives 1 - (its fraction of atomic calls).

An episode's task sketch is its primitives up to the one that first solved the task (`solved_at` in
the evaluation files): episodes run on to the horizon after success, and what the policy does while
holding a solved state (MAPLE's Lift policies keep calling atomic) is not part of how it solved it.
Failed episodes, and files written before `solved_at` was recorded, use the whole sequence.
"""

from __future__ import annotations

import itertools
from collections.abc import Sequence

from maple_rl.prior.edit_distance import edit_distance

ATOMIC = "atomic"


def task_sketch(episode: dict) -> list[str]:
    """An evaluation episode's primitives up to the first success (all of them when never solved)."""
    solved_at = episode.get("solved_at")
    return list(episode["primitives"][:solved_at] if solved_at is not None else episode["primitives"])


def _tokens(sketch: Sequence[str], copy: int, atomic: str) -> list[str]:
    # Unique per position and per copy, so an atomic call never matches anything.
    return [f"{atomic}#{copy}#{i}" if name == atomic else name for i, name in enumerate(sketch)]


def sketch_similarity(a: Sequence[str], b: Sequence[str], atomic: str = ATOMIC) -> float:
    """1 - Levenshtein(a, b) / max length, with atomic calls matching nothing."""
    longest = max(len(a), len(b))
    if longest == 0:
        return 1.0
    return 1.0 - edit_distance(_tokens(a, 0, atomic), _tokens(b, 1, atomic)) / longest


def compositionality_score(sketches: Sequence[Sequence[str]], atomic: str = ATOMIC) -> float:
    """f_comp: mean pairwise sketch similarity (see the module docstring); NaN without sketches."""
    if not sketches:
        return float("nan")
    pairs = list(itertools.combinations(range(len(sketches)), 2)) or [(0, 0)]
    return sum(sketch_similarity(sketches[i], sketches[j], atomic) for i, j in pairs) / len(pairs)


def mean_edit_distance(sketches: Sequence[Sequence[str]], reference: Sequence[str]) -> float:
    """Mean Levenshtein distance (in primitives) between each sketch and the reference sequence."""
    if not sketches:
        return float("nan")
    return sum(edit_distance(list(sketch), list(reference)) for sketch in sketches) / len(sketches)
