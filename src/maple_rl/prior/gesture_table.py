"""Which primitive word each hand gesture stands for; defaults in the spirit of the thesis's toolbox."""

from __future__ import annotations

from pathlib import Path

from maple_rl.errors import UserError
from maple_rl.prior.gesture_data import GESTURE_NAMES
from maple_rl.prior.sequence import read_data_file

# Gesture -> primitive word (resolved through the synonym table) or None (the gesture adds no step: a
# separator, e.g. to demonstrate the same primitive twice in a row).
DEFAULT_GESTURE_TABLE: dict[str, str | None] = {
    "grab": "grasp",  # closed fist
    "pinch": "grasp",  # thumb and index closing
    "point": "reach",  # index pointing at a target
    "two": "push",
    "three": "align",
    "four": "release",  # opening hand
    "five": "release",  # open hand
    "thumbsup": "atomic",
}


def load_gesture_table(path: str | Path | None = None) -> dict[str, str | None]:
    """The default table, with the entries of a YAML/JSON mapping file (gesture: word or null) on top."""
    table = dict(DEFAULT_GESTURE_TABLE)
    if path is None:
        return table
    path = Path(path).expanduser()
    if not path.is_file():
        raise UserError(f"gesture table {path} does not exist")
    content = read_data_file(path, "gesture table")
    if not isinstance(content, dict):
        raise UserError(f"gesture table {path} must be a mapping gesture: primitive word (or null)")
    for gesture, word in content.items():
        if gesture not in GESTURE_NAMES:
            raise UserError(
                f"gesture table {path}: unknown gesture {gesture!r}; gestures: {', '.join(GESTURE_NAMES)}"
            )
        if word is not None and not isinstance(word, str):
            raise UserError(f"gesture table {path}: {gesture!r} must map to a primitive word or null")
        table[gesture] = word
    return table
