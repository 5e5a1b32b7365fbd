"""A sweep's `manifest.json`: every run, its overrides and its state, safe to update from many processes."""

from __future__ import annotations

import contextlib
import fcntl
import json
import os
import tempfile
from collections.abc import Iterator
from dataclasses import asdict, dataclass, field
from pathlib import Path

from maple_rl.errors import UserError

STATES = ("pending", "running", "done", "failed")
MANIFEST_NAME = "manifest.json"


@dataclass
class RunEntry:
    """One run of a sweep: name (its slot directory), overrides, run directory (relative) and state."""

    name: str
    overrides: dict[str, str]
    dir: str
    state: str = "pending"
    error: str = ""


@dataclass
class Manifest:
    """All runs of a sweep plus the preset they start from."""

    preset: str
    runs: list[RunEntry] = field(default_factory=list)

    def by_name(self) -> dict[str, RunEntry]:
        """Runs keyed by name."""
        return {run.name: run for run in self.runs}


def manifest_path(sweep_dir: str | os.PathLike) -> Path:
    """Where a sweep's manifest lives."""
    return Path(sweep_dir) / MANIFEST_NAME


def read_manifest(sweep_dir: str | os.PathLike) -> Manifest:
    """Load `SWEEP/manifest.json`."""
    path = manifest_path(sweep_dir)
    if not path.is_file():
        raise UserError(f"no sweep manifest at {path}")
    data = json.loads(path.read_text())
    return Manifest(preset=data.get("preset", ""), runs=[RunEntry(**run) for run in data["runs"]])


def write_manifest(sweep_dir: str | os.PathLike, manifest: Manifest) -> None:
    """Write the manifest atomically (temp file + rename), so a reader never sees half a file."""
    path = manifest_path(sweep_dir)
    path.parent.mkdir(parents=True, exist_ok=True)
    text = json.dumps({"preset": manifest.preset, "runs": [asdict(run) for run in manifest.runs]}, indent=2)
    fd, tmp = tempfile.mkstemp(dir=path.parent, prefix=".manifest.", suffix=".tmp")
    with os.fdopen(fd, "w") as handle:
        handle.write(text + "\n")
    os.replace(tmp, path)


@contextlib.contextmanager
def locked_manifest(sweep_dir: str | os.PathLike) -> Iterator[Manifest]:
    """Read-modify-write the manifest under an exclusive file lock (workers update it concurrently)."""
    lock_path = Path(sweep_dir) / ".manifest.lock"
    lock_path.parent.mkdir(parents=True, exist_ok=True)
    with open(lock_path, "a") as lock:
        fcntl.flock(lock, fcntl.LOCK_EX)
        try:
            manifest = read_manifest(sweep_dir)
            yield manifest
            write_manifest(sweep_dir, manifest)
        finally:
            fcntl.flock(lock, fcntl.LOCK_UN)


def set_state(
    sweep_dir: str | os.PathLike, name: str, state: str, error: str = "", run_dir: str = ""
) -> None:
    """Record a run's new state, the error text of a failure, and the run directory once known."""
    if state not in STATES:
        raise ValueError(f"unknown run state {state!r}; valid states: {', '.join(STATES)}")
    with locked_manifest(sweep_dir) as manifest:
        run = manifest.by_name()[name]
        run.state = state
        run.error = error
        run.dir = run_dir or run.dir
