"""The random numbers of one hybrid SAC update, drawn apart from the update so two learners can share them."""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor


@dataclass
class UpdateNoise:
    """The random numbers of one update; give two learners the same ones to compare them exactly."""

    policy_eps: Tensor  # (K, B, P) standard normal: one reparameterised x_k per head
    next_eps: Tensor  # (B, P) standard normal: x' ~ pi_param(. | s', k')
    next_gumbel: Tensor  # (B, K) standard Gumbel: k' = argmax(log pi(. | s') + gumbel) ~ pi(. | s')

    @staticmethod
    def sample(
        batch_size: int, num_primitives: int, param_dim: int, device: torch.device, generator: torch.Generator
    ) -> UpdateNoise:
        """Fresh noise for one update."""

        def normal(*shape: int) -> Tensor:
            return torch.randn(*shape, device=device, generator=generator)

        # -log(-log U): torch's exponential_ is a scalar loop on the CPU, slower than rand and two logs
        # (docs/performance.md#learner-the-update).
        uniform = torch.rand(batch_size, num_primitives, device=device, generator=generator)
        return UpdateNoise(
            policy_eps=normal(num_primitives, batch_size, param_dim),
            next_eps=normal(batch_size, param_dim),
            next_gumbel=uniform.log_().neg_().log_().neg_(),
        )
