"""The mapping f: Z -> O_p (thesis 5.1.2): a human description becomes a K x T one-hot primitive matrix."""

from __future__ import annotations

import json
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol, runtime_checkable

import numpy as np

from maple_rl.errors import UserError
from maple_rl.prior.vocabulary import canonical_primitive, normalize_word, vocabulary_words

Description = str | Path | Sequence[str]

DESCRIPTION_FILE_SUFFIXES = (".yaml", ".yml", ".json")


@dataclass(frozen=True)
class PrimitiveSequence:
    """A primitive sequence for one task: the names and their K x T one-hot matrix (task order rows)."""

    names: tuple[str, ...]
    primitive_names: tuple[str, ...]
    matrix: np.ndarray = field(init=False, repr=False, compare=False)

    def __post_init__(self) -> None:
        unknown = [name for name in self.names if name not in self.primitive_names]
        if unknown:
            raise UserError(f"primitives {unknown} are not among the task's {list(self.primitive_names)}")
        matrix = np.zeros((len(self.primitive_names), len(self.names)), dtype=np.float32)
        matrix[self.indices, np.arange(len(self.names))] = 1.0
        object.__setattr__(self, "matrix", matrix)

    @property
    def indices(self) -> list[int]:
        """Row index of each step's primitive in the task's primitive order."""
        return [self.primitive_names.index(name) for name in self.names]

    def __len__(self) -> int:
        return len(self.names)


@runtime_checkable
class SequenceMapping(Protocol):
    """The mapping f: Z -> O_p; the direct word mapping and the gesture recogniser both implement it."""

    def __call__(self, description: Description) -> PrimitiveSequence:
        """Map one description to the task's primitive sequence."""
        ...


class DirectMapping:
    """One-to-one mapping of primitive words (with synonyms) onto a task's primitives."""

    def __init__(self, primitive_names: Sequence[str]) -> None:
        if not primitive_names:
            raise UserError("the task has no primitives to map a description onto")
        self.primitive_names = tuple(primitive_names)
        self._task_words = {normalize_word(name): name for name in self.primitive_names}

    def __call__(self, description: Description) -> PrimitiveSequence:
        """Map words such as "grasp, reach, release" (string, list, or YAML/JSON file) to a sequence."""
        words = self._split(read_description_words(description))
        if not words:
            raise UserError(f"the description is empty; give primitive words such as: {self._accepted()}")
        return PrimitiveSequence(tuple(self.primitive_for(word) for word in words), self.primitive_names)

    def primitive_for(self, word: str) -> str:
        """The task primitive one word names; a UserError listing the accepted words if there is none."""
        normalized = normalize_word(word)
        if normalized in self._task_words:
            return self._task_words[normalized]
        canonical = canonical_primitive(normalized)
        if canonical is None:
            raise UserError(f"unknown primitive word {word!r}; accepted words: {self._accepted()}")
        candidates = [name for name in self.primitive_names if canonical_primitive(name) == canonical]
        if len(candidates) > 1:
            candidates = [name for name in candidates if normalize_word(name) == canonical]
        if len(candidates) != 1:
            raise UserError(
                f"{word!r} means the {canonical!r} primitive, which this task does not have "
                f"(its primitives: {', '.join(self.primitive_names)}); accepted words: {self._accepted()}"
            )
        return candidates[0]

    def _split(self, chunks: list[str]) -> list[str]:
        # Separators are commas, semicolons and arrows; inside a chunk words are split on whitespace, but a
        # known two-word phrase ("let go", "pick up") stays one word.
        words: list[str] = []
        for chunk in chunks:
            for part in re.split(r"->|→|[,;|]", chunk):
                tokens = normalize_word(part).split()
                i = 0
                while i < len(tokens):
                    pair = " ".join(tokens[i : i + 2])
                    if len(tokens) > i + 1 and self._known(pair):
                        words.append(pair)
                        i += 2
                    else:
                        words.append(tokens[i])
                        i += 1
        return words

    def _known(self, word: str) -> bool:
        return word in self._task_words or canonical_primitive(word) is not None

    def _accepted(self) -> str:
        # Only words that resolve to one of this task's primitives are worth listing.
        accepted = set(self._task_words)
        for word in vocabulary_words():
            canonical = canonical_primitive(word)
            if any(canonical_primitive(name) == canonical for name in self.primitive_names):
                accepted.add(word)
        return ", ".join(sorted(accepted))


def read_description_words(description: Description) -> list[str]:
    """The raw word chunks of a description: a string, a list of words, or a YAML/JSON file of either."""
    if isinstance(description, Path) or (
        isinstance(description, str) and description.strip().lower().endswith(DESCRIPTION_FILE_SUFFIXES)
    ):
        return read_description_file(Path(description))
    if isinstance(description, str):
        return [description]
    if isinstance(description, Sequence) and all(isinstance(word, str) for word in description):
        return list(description)
    raise UserError(
        f"a description is a string, a list of words or a YAML/JSON file, not {type(description).__name__}"
    )


def read_data_file(path: Path, what: str) -> Any:
    """The content of a JSON (.json) or YAML file; a malformed file is a UserError naming it as `what`."""
    import yaml  # deferred: only prior and gesture-table files need it

    is_json = path.suffix.lower() == ".json"
    try:
        text = path.read_text()
        return json.loads(text) if is_json else yaml.safe_load(text)
    except (UnicodeDecodeError, json.JSONDecodeError, yaml.YAMLError) as err:
        message = " ".join(str(err).split())  # YAML errors span lines
        raise UserError(f"{what} {path} is not valid {'JSON' if is_json else 'YAML'}: {message}") from None


def read_description_file(path: Path) -> list[str]:
    """Words from a YAML/JSON file holding a list of words or a mapping with key `sequence`."""
    if not path.is_file():
        raise UserError(f"description file {path} does not exist")
    if path.suffix.lower() not in DESCRIPTION_FILE_SUFFIXES:
        raise UserError(f"description file {path} must end in {', '.join(DESCRIPTION_FILE_SUFFIXES)}")
    content = read_data_file(path, "description file")
    if isinstance(content, dict):
        if "sequence" not in content:
            raise UserError(f"description file {path} is a mapping without the key 'sequence'")
        content = content["sequence"]
    if isinstance(content, str):
        return [content]
    if isinstance(content, list) and all(isinstance(word, str) for word in content):
        return content
    raise UserError(f"description file {path} must hold a list of primitive words (or 'sequence: [...]')")
