"""Whether the learner's thread count may change during a run: one update, bit-identical at each count."""

from __future__ import annotations

import copy

import torch

from maple_rl.learner.noise import UpdateNoise
from maple_rl.learner.replay import Batch
from maple_rl.learner.sac import HybridSAC


def update_is_thread_invariant(agent: HybridSAC, thread_counts: tuple[int, ...]) -> bool:
    """Whether one update of `agent` gives bit-identical weights at each of these thread counts.

    The update runs on deep copies (the agent and torch's RNGs are untouched), on a random batch of the
    agent's sizes: whether a kernel splits its sums differently with more threads depends on shapes,
    not values. Which updates are invariant on which CPUs: docs/performance.md#threads-and-the-allocator.
    """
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
