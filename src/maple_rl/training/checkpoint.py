"""Checkpoint files: written atomically, recognised by a format tag, loaded with clear errors."""

from __future__ import annotations

import os
import tempfile
from pathlib import Path
from typing import Any

import torch

from maple_rl.errors import UserError

CHECKPOINT_FORMAT = "maple-rl-checkpoint"
CHECKPOINT_VERSION = 1
REQUIRED_KEYS = ("epoch", "agent", "rng", "counters", "dims")
POLICY_NETWORKS = ("task_policy", "param_policy")  # what acting needs of HybridSAC's state


def policy_state(state: dict[str, Any]) -> dict[str, Any]:
    """A checkpoint state cut to what acting needs: the policy networks, no critics, optimizer or replay."""
    agent = state["agent"]
    kept = {name: agent[name] for name in POLICY_NETWORKS}
    return {
        "epoch": state["epoch"],
        "dims": state["dims"],
        "counters": state["counters"],
        "rng": state["rng"],
        "agent": {"dims": agent["dims"], "epoch": agent["epoch"], **kept},
        "replay": None,
        "policy_only": True,
    }


def save_checkpoint(path: Path, state: dict[str, Any]) -> None:
    """torch.save `state` to `path` via a temporary file in the same folder and os.replace."""
    path.parent.mkdir(parents=True, exist_ok=True)
    payload = {"format": CHECKPOINT_FORMAT, "version": CHECKPOINT_VERSION, **state}
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as f:
            torch.save(payload, f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)  # a reader sees the old file or the new one, never half of one
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def load_checkpoint(path: Path) -> dict[str, Any]:
    """The state saved by save_checkpoint; a UserError naming the file if it is missing or corrupt."""
    path = Path(path)
    if not path.is_file():
        raise UserError(f"checkpoint {path} does not exist")
    try:
        # weights_only=False: the file holds numpy RNG states; only load your own runs. mmap: the tensors
        # (the replay's rows above all) are read from the file as they are copied, not into memory first.
        state = torch.load(path, map_location="cpu", weights_only=False, mmap=True)
    except Exception as err:  # torch raises many kinds for damaged files (pickle, zip, EOF, runtime)
        raise UserError(f"checkpoint {path} is corrupt or not a maple-rl checkpoint: {err}") from None
    if not isinstance(state, dict) or state.get("format") != CHECKPOINT_FORMAT:
        raise UserError(f"checkpoint {path} is corrupt or not a maple-rl checkpoint: no maple-rl format tag")
    if state.get("version") != CHECKPOINT_VERSION:
        raise UserError(
            f"checkpoint {path} has format version {state.get('version')}, this maple-rl reads "
            f"version {CHECKPOINT_VERSION}"
        )
    missing = [key for key in REQUIRED_KEYS if key not in state]
    if missing:
        raise UserError(f"checkpoint {path} is corrupt or not a maple-rl checkpoint: missing {missing}")
    return state


def find_checkpoint(run_dir: Path, checkpoint: str | Path | None = None) -> Path:
    """`checkpoint` if given (absolute, or relative to the run's checkpoints/), else latest.pt."""
    if checkpoint is None:
        path = Path(run_dir) / "checkpoints" / "latest.pt"
    else:
        path = Path(checkpoint)
        if not path.is_absolute() and not path.exists():
            path = Path(run_dir) / "checkpoints" / path
    if not path.is_file():
        raise UserError(f"no checkpoint {path}; train the run first or pass --checkpoint")
    return path
