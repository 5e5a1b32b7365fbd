"""Replay buffer of primitive-level transitions (one transition = one executed primitive)."""

from __future__ import annotations

import mmap
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor


@dataclass
class Batch:
    """A minibatch of transitions as tensors on the learner's device."""

    obs: Tensor  # (B, obs_dim) float32
    k: Tensor  # (B,) int64 primitive index
    x: Tensor  # (B, P) float32 primitive parameters in [-1, 1]
    reward: Tensor  # (B,) float32
    next_obs: Tensor  # (B, obs_dim) float32
    terminal: Tensor  # (B,) float32, 1.0 where the episode ended in a terminal state


class ReplayBuffer:
    """Fixed-capacity ring buffer in numpy; sampling (uniform, with replacement) uses its own RNG."""

    FIELDS = ("obs", "k", "x", "reward", "next_obs", "terminal")
    VECTOR_FIELDS = ("obs", "x", "next_obs")

    def __init__(self, capacity: int, obs_dim: int, param_dim: int, seed: int = 0) -> None:
        if capacity < 1 or obs_dim < 1 or param_dim < 0:
            raise ValueError(
                f"ReplayBuffer needs capacity >= 1, obs_dim >= 1 and param_dim >= 0, "
                f"got {capacity}, {obs_dim}, {param_dim}"
            )
        self.capacity, self.obs_dim, self.param_dim = capacity, obs_dim, param_dim
        # One row per transition, the fields side by side (k as float32, exact below 2^24), so a batch is
        # one gather of adjacent bytes, not six scattered ones. The rows live in an anonymous mapping,
        # whose zero pages the kernel maps only as they are written, so a 1e6 buffer costs memory only
        # as it fills (np.zeros does so under glibc, but tcmalloc's calloc writes every page at once).
        widths = {"obs": obs_dim, "k": 1, "x": param_dim, "reward": 1, "next_obs": obs_dim, "terminal": 1}
        width = sum(widths.values())
        self.rows = np.frombuffer(mmap.mmap(-1, capacity * width * 4), np.float32).reshape(capacity, width)
        self.columns: dict[str, slice | int] = {}  # vector fields a slice of columns, scalars one column
        start = 0
        for name, width in widths.items():
            self.columns[name] = slice(start, start + width) if name in self.VECTOR_FIELDS else start
            start += width
            setattr(self, name, self.rows[:, self.columns[name]])  # views into self.rows
        self.pointer = 0  # next slot to write
        self.size = 0
        self.rng = np.random.default_rng(seed)

    def __len__(self) -> int:
        return self.size

    def add(self, obs, k, x, reward, next_obs, terminal) -> None:
        """Store one transition, or N at once (obs of shape (N, obs_dim)); the oldest are overwritten."""
        obs = np.asarray(obs, np.float32).reshape(-1, self.obs_dim)
        count = len(obs)
        rows = {
            "obs": obs,
            "k": np.asarray(k, np.int64).reshape(count),
            "x": np.asarray(x, np.float32).reshape(count, self.param_dim),
            "reward": np.asarray(reward, np.float32).reshape(count),
            "next_obs": np.asarray(next_obs, np.float32).reshape(count, self.obs_dim),
            "terminal": np.asarray(terminal, np.float32).reshape(count),
        }
        slots = (self.pointer + np.arange(count)) % self.capacity
        for name, values in rows.items():
            getattr(self, name)[slots] = values
        self.pointer = int((self.pointer + count) % self.capacity)
        self.size = min(self.size + count, self.capacity)

    def sample(self, batch_size: int, device: str | torch.device = "cpu") -> Batch:
        """Draw batch_size transitions uniformly with replacement."""
        if self.size == 0:
            raise ValueError("cannot sample from an empty replay buffer: add transitions first")
        index = self.rng.integers(0, self.size, batch_size)
        rows = torch.from_numpy(self.rows[index]).to(device)
        fields = {name: rows[:, column] for name, column in self.columns.items()}
        fields["k"] = fields["k"].long()
        return Batch(**fields)

    def state_dict(self) -> dict:
        """The stored transitions (the filled rows), the write position and the RNG state.

        The rows are a tensor view of the buffer, not a copy: torch.save writes a tensor's bytes
        straight to the file, where numpy arrays are pickled through several copies, and an allocator
        that keeps what it freed (tcmalloc) then grows by those copies at every checkpoint. Save the
        state before adding to the buffer again.
        """
        return {
            "rows": torch.from_numpy(self.rows[: self.size]),
            "capacity": self.capacity,
            "obs_dim": self.obs_dim,
            "param_dim": self.param_dim,
            "pointer": self.pointer,
            "size": self.size,
            "rng": self.rng.bit_generator.state,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore a buffer saved by state_dict; its capacity and dimensions must match this one."""
        saved = (state["capacity"], state["obs_dim"], state["param_dim"])
        if saved != (self.capacity, self.obs_dim, self.param_dim):
            raise ValueError(
                f"replay state has (capacity, obs_dim, param_dim) = {saved}, "
                f"this buffer {(self.capacity, self.obs_dim, self.param_dim)}: create it with the same sizes"
            )
        self.size, self.pointer = int(state["size"]), int(state["pointer"])
        if "rows" in state:
            self.rows[: self.size] = np.asarray(state["rows"])
        else:  # checkpoints written before the rows were saved whole: one array per field
            for name in self.FIELDS:
                getattr(self, name)[: self.size] = state[name]
        self.rng.bit_generator.state = state["rng"]
