"""Prior knowledge (thesis chapter 5): description -> primitive sequence, o_p(t), reward shaping, gestures.

Importing this package needs numpy only; the gesture classifier (torch) loads when a gesture file is read.
"""

from maple_rl.prior.edit_distance import edit_distance
from maple_rl.prior.gesture_mapping import GestureMapping, sequence_from_gesture_file
from maple_rl.prior.knowledge import PriorKnowledge
from maple_rl.prior.parse import parse_sequence
from maple_rl.prior.sequence import DirectMapping, PrimitiveSequence, SequenceMapping

__all__ = [
    "DirectMapping",
    "GestureMapping",
    "PrimitiveSequence",
    "PriorKnowledge",
    "SequenceMapping",
    "edit_distance",
    "parse_sequence",
    "sequence_from_gesture_file",
]
