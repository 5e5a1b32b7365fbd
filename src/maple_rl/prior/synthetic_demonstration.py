"""Demonstrations built from held-out recordings: a reference sequence acted out gesture by gesture,
with a fraction of frames replaced by other gestures, then recognised again (the `gestures demo` check)."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from maple_rl.errors import UserError
from maple_rl.prior.demonstration_file import save_demonstration
from maple_rl.prior.edit_distance import edit_distance
from maple_rl.prior.gesture_data import GestureDataset, load_gesture_data
from maple_rl.prior.gesture_mapping import DEFAULT_MIN_FRAMES, GestureMapping
from maple_rl.prior.gesture_table import load_gesture_table
from maple_rl.prior.parse import parse_sequence
from maple_rl.prior.sequence import DirectMapping
from maple_rl.prior.vocabulary import SYNONYMS, canonical_primitive


@dataclass(frozen=True)
class DemoResult:
    """The JSON-able summary of a demo run and the frames of its first demonstration (for --save)."""

    summary: dict
    first_frames: np.ndarray


@dataclass(frozen=True)
class DemoConfig:
    """How a demonstration is acted out and segmented."""

    frames_per_step: int = 20
    noise: float = 0.0
    seed: int = 0
    episodes: int = 1


def reference_from_sequence(sequence: str) -> list[str]:
    """Reference primitive names of a description such as "grasp, reach, release" (canonical names)."""
    return list(parse_sequence(sequence, list(SYNONYMS)).names)


def reference_from_task(task: str) -> list[str]:
    """Reference primitive names of a task's scripted plan (`maple_rl.sim.registry.reference_sequence`)."""
    from maple_rl.sim.registry import reference_sequence  # deferred: only --task needs the task suite

    try:
        reference = list(reference_sequence(task))
    except (KeyError, NotImplementedError) as err:
        raise UserError(f"task {task!r} has no scripted plan ({err}); pass --sequence instead") from None
    if not reference:
        raise UserError(f"task {task!r} has no scripted plan; pass --sequence instead")
    return reference


def demo_primitive_names(reference: Sequence[str]) -> list[str]:
    """The reference's own names plus every canonical primitive they do not already cover."""
    names = list(dict.fromkeys(reference))
    covered = {canonical_primitive(name) or name for name in names}
    return names + [canonical for canonical in SYNONYMS if canonical not in covered]


def gestures_for_sequence(
    reference: Sequence[str], table: dict[str, str | None], primitive_names: Sequence[str]
) -> list[str]:
    """For each reference primitive, the first gesture of the table that stands for it."""
    words = DirectMapping(primitive_names)
    gesture_of: dict[str, str] = {}
    for gesture, word in table.items():
        if word is None:
            continue
        try:
            gesture_of.setdefault(words.primitive_for(word), gesture)
        except ValueError:  # a gesture for a primitive this task lacks; no step uses it
            continue
    missing = [name for name in reference if name not in gesture_of]
    if missing:
        raise UserError(f"no gesture in the gesture table stands for {missing}; table: {table}")
    return [gesture_of[name] for name in reference]


def build_demonstration(
    gestures: Sequence[str],
    dataset: GestureDataset,
    frames_per_step: int,
    noise: float,
    rng: np.random.Generator,
) -> tuple[np.ndarray, np.ndarray]:
    """Frames acting out `gestures` from the TEST split, `noise` of them replaced by other gestures' frames;
    also the true class index of every frame."""
    if frames_per_step < 1:
        raise UserError(f"frames per step must be >= 1, got {frames_per_step}")
    if not 0.0 <= noise <= 1.0:
        raise UserError(f"noise is a fraction of frames in [0, 1], got {noise}")
    num_classes = len(dataset.class_names)
    steps, truth = [], []
    for gesture in gestures:
        pool = dataset.test_frames_of(gesture)
        steps.append(pool[rng.choice(len(pool), frames_per_step, replace=frames_per_step > len(pool))])
        truth.append(np.full(frames_per_step, dataset.class_names.index(gesture)))
    frames, labels = np.concatenate(steps), np.concatenate(truth)
    for index in rng.choice(len(frames), int(round(noise * len(frames))), replace=False):
        other = rng.choice([c for c in range(num_classes) if c != labels[index]])
        pool = dataset.X_test[dataset.y_test == other]
        frames[index] = pool[rng.integers(len(pool))]
        labels[index] = other
    return frames, labels


def run_demo(
    reference: Sequence[str],
    dataset: GestureDataset,
    mapping: GestureMapping,
    config: DemoConfig,
) -> DemoResult:
    """Act out and recognise `reference` over `config.episodes` seeds; the first episode in detail."""
    gestures = gestures_for_sequence(reference, mapping.table, mapping.words.primitive_names)
    episodes = []
    for episode in range(config.episodes):
        rng = np.random.default_rng(config.seed + episode)
        frames, _ = build_demonstration(gestures, dataset, config.frames_per_step, config.noise, rng)
        try:
            recognised = list(mapping(frames).names)
        except ValueError:  # nothing held long enough: an empty recognition
            recognised = []
        episodes.append(
            {
                "recognised": recognised,
                "edit_distance": edit_distance(recognised, reference),
                "frames": frames,
            }
        )
    first = episodes[0]
    summary = {
        "reference": list(reference),
        "gestures": gestures,
        "recognised": first["recognised"],
        "edit_distance": first["edit_distance"],
        "episodes": config.episodes,
        "exact_recovery_rate": float(np.mean([e["edit_distance"] == 0 for e in episodes])),
        "mean_edit_distance": float(np.mean([e["edit_distance"] for e in episodes])),
        "noise": config.noise,
        "frames_per_step": config.frames_per_step,
        "min_frames": mapping.min_frames,
        "seed": config.seed,
    }
    return DemoResult(summary, first["frames"])


def gesture_demo(
    data: str | Path,
    reference: Sequence[str],
    config: DemoConfig,
    model_path: str | Path | None = None,
    table_path: str | Path | None = None,
    min_frames: int = DEFAULT_MIN_FRAMES,
    save: str | Path | None = None,
) -> dict:
    """`maple-rl gestures demo`: load (or train) the classifier, run the demo, optionally save episode 1."""
    from maple_rl.prior.gesture_classifier import load_or_train_classifier

    dataset = load_gesture_data(data)
    classifier, _ = load_or_train_classifier(dataset, model_path)
    mapping = GestureMapping(
        classifier, demo_primitive_names(reference), load_gesture_table(table_path), min_frames
    )
    result = run_demo(reference, dataset, mapping, config)
    if save is not None:
        result.summary["saved"] = str(save_demonstration(save, result.first_frames, min_frames, reference))
    return result.summary
