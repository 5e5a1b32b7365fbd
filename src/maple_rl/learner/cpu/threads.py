"""How many torch threads the learner uses ("auto" resolved), and setting that count for a run or a block."""

from __future__ import annotations

import contextlib
import os
from collections.abc import Iterator

import torch

# Two threads make a MAPLE-sized update faster than one on the project's 2-CPU machines; more were
# never measured, so "auto" stops at two (docs/performance.md#threads-and-the-allocator).
AUTO_MAX_THREADS = 2


def resolve_threads(requested: int) -> int:
    """`requested` torch threads, or for 0 ("auto") the CPUs this process may run on, at most two."""
    return requested or min(AUTO_MAX_THREADS, len(os.sched_getaffinity(0)))


def start_intra_op_workers() -> None:
    """Have torch create its intra-op (OpenMP) threads now, with this thread's current CPU affinity.

    New threads inherit the affinity of the thread that creates them, so a process that is about to pin
    its main thread to one CPU calls this first to keep its worker threads free to run elsewhere.
    """
    torch.ones(1 << 20).add_(1.0)  # big enough for a parallel region with every thread


def set_threads(count: int) -> None:
    """torch.set_num_threads(count), skipped when torch already uses that many."""
    if torch.get_num_threads() != count:
        torch.set_num_threads(count)


@contextlib.contextmanager
def one_thread() -> Iterator[None]:
    """torch on one thread inside the block; the previous count is restored after it.

    Acting runs a few tiny matmuls between simulator steps. With two threads each of them wakes the
    second thread, and where the other CPU is busy (another run, the pipelined collector's CPU) that
    thread waits for a time slice, many times the matmul's own cost (docs/performance.md#acting).
    """
    previous = torch.get_num_threads()
    set_threads(1)
    try:
        yield
    finally:
        set_threads(previous)
