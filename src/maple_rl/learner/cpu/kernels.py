"""The update's pieces on the CPU machinery, behind `learner.kernels.PlainKernels`'s methods."""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import Tensor

from maple_rl.learner.cpu.policy_objective import PolicyObjective, tanh_gaussian_sample
from maple_rl.learner.cpu.stacked import FusedStackedMLP
from maple_rl.learner.cpu.weight_cache import StaleAfterStep
from maple_rl.learner.kernels import PlainKernels


class CpuKernels(PlainKernels):
    """Fused stacked networks, the policy objective as one node with numba passes, the weight cache.

    The same numbers as `PlainKernels` up to fp32 rounding (bf16 within its documented tolerance);
    docs/performance.md#learner-the-update describes each piece.
    """

    name = "cpu"

    def network(
        self, num_members: int, in_dim: int, out_dim: int, hidden_size: int, num_layers: int, last_init: float
    ) -> FusedStackedMLP:
        """A `cpu.stacked.FusedStackedMLP` computing in this compute dtype."""
        return FusedStackedMLP(
            num_members, in_dim, out_dim, hidden_size, num_layers, last_init, self.compute_dtype
        )

    def tanh_gaussian(self, head_output: Tensor, noise: Tensor) -> tuple[Tensor, Tensor]:
        """As `PlainKernels.tanh_gaussian`, without gradients, the log-probability in one numba pass."""
        sample = tanh_gaussian_sample(head_output, noise)
        return sample.x, sample.log_prob

    def policy_objective(
        self,
        critic: FusedStackedMLP,
        heads: Tensor,
        log_pi_task: Tensor,
        noise: Tensor,
        obs: Tensor,
        one_hots: Tensor,
        alpha_task: Tensor,
        alpha_param: Tensor,
    ) -> tuple[Tensor, Tensor, Tensor]:
        """As `PlainKernels.policy_objective`: the frozen critics' minimum and its x gradient without
        autograd (`FusedStackedMLP.frozen_min_with_x_grad`), then one `PolicyObjective` node."""
        num_primitives, rows = log_pi_task.shape
        sample = tanh_gaussian_sample(heads, noise)  # (K, B, P)
        dtype = critic.compute_dtype  # the critics' input is cast to it anyway: cast the K x smaller parts
        states = torch.cat(
            [
                obs.to(dtype).expand(num_primitives, rows, -1),
                one_hots.to(dtype)[:, None, :].expand(num_primitives, rows, num_primitives),
            ],
            -1,
        )
        flat = num_primitives * rows
        q, q_x_grad = critic.frozen_min_with_x_grad(states.view(flat, -1), sample.x.view(flat, -1))
        return PolicyObjective.apply(
            heads,
            log_pi_task,
            noise,
            sample,
            q.view(num_primitives, rows),
            q_x_grad.view(num_primitives, rows, -1),
            alpha_task,
            alpha_param,
        )

    def watch_optimizer(self, optimizer: torch.optim.Optimizer, networks: Iterable[FusedStackedMLP]) -> None:
        """Mark the networks' cached weights stale after every step: fused Adam bumps no version counters."""
        optimizer.register_step_post_hook(StaleAfterStep(networks))
