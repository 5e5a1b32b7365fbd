"""How many torch threads the learner uses, and whether that number may change during a run."""

from __future__ import annotations

import contextlib
import copy
import os
from collections.abc import Iterator
from typing import TYPE_CHECKING

import torch

from maple_rl.learner.replay import Batch

if TYPE_CHECKING:
    from maple_rl.learner.sac import HybridSAC

# Two threads make a MAPLE-sized update about 1.3x faster than one on the project's 2-CPU machines
# (docs/performance.md); more threads were never measured there, so "auto" stops at two.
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
    thread waits for it: 5-8 ms per matmul instead of about 30 us, measured on the project machines.
    """
    previous = torch.get_num_threads()
    set_threads(1)
    try:
        yield
    finally:
        set_threads(previous)


def update_is_thread_invariant(agent: HybridSAC, thread_counts: tuple[int, ...]) -> bool:
    """Whether one update of `agent` gives bit-identical weights at each of these thread counts.

    The update runs on deep copies (the agent and torch's RNGs are untouched), on a random batch of the
    agent's sizes: whether a kernel splits its sums differently with more threads depends on shapes,
    not values. On the project CPUs the bf16 update is invariant at 1 and 2 threads, the fp32 one not.
    """
    from maple_rl.learner.sac import UpdateNoise  # sac imports this module

    generator = torch.Generator(device=agent.device).manual_seed(0)
    size = agent.config.batch_size
    obs_dim, num_primitives, param_dim = agent.obs_dim, agent.num_primitives, agent.param_dim

    def uniform(*shape: int) -> torch.Tensor:
        return torch.rand(*shape, device=agent.device, generator=generator) * 2 - 1

    batch = Batch(
        obs=uniform(size, obs_dim),
        k=torch.randint(0, num_primitives, (size,), device=agent.device, generator=generator),
        x=uniform(size, param_dim),
        reward=uniform(size),
        next_obs=uniform(size, obs_dim),
        terminal=torch.zeros(size, device=agent.device),
    )
    noise = UpdateNoise.sample(size, num_primitives, param_dim, agent.device, generator)
    previous = torch.get_num_threads()
    weights = []
    try:
        for count in thread_counts:
            torch.set_num_threads(count)
            learner = copy.deepcopy(agent)
            learner.update(batch, noise)
            weights.append([p.detach() for p in learner.optimizer.param_groups[0]["params"]])
    finally:
        torch.set_num_threads(previous)
    first = weights[0]
    return all(torch.equal(a, b) for other in weights[1:] for a, b in zip(first, other, strict=True))
