"""How the update's pieces are computed, chosen once per learner (`sac.kernels`): plain torch ops here.

`HybridSAC` builds its networks and computes the target's sample and the policy objective through
one of these objects. `PlainKernels` is plain torch on any device, autograd forming every gradient;
`learner.cpu.kernels.CpuKernels` computes the same pieces with the CPU machinery of `learner.cpu`.
"""

from __future__ import annotations

from collections.abc import Iterable

import torch
from torch import Tensor

from maple_rl.learner.losses import tanh_gaussian
from maple_rl.learner.networks import StackedMLP


class PlainKernels:
    """The update's pieces in plain torch ops: stacked networks with autograd, `losses`'s formulas."""

    name = "plain"

    def __init__(self, compute_dtype: torch.dtype = torch.float32) -> None:
        self.compute_dtype = compute_dtype

    def network(
        self, num_members: int, in_dim: int, out_dim: int, hidden_size: int, num_layers: int, last_init: float
    ) -> StackedMLP:
        """A stack of `num_members` MLPs (`networks.StackedMLP`) computing in this compute dtype."""
        dtype = self.compute_dtype
        return StackedMLP(num_members, in_dim, out_dim, hidden_size, num_layers, last_init, dtype)

    def tanh_gaussian(self, head_output: Tensor, noise: Tensor) -> tuple[Tensor, Tensor]:
        """(x, log pi_param(x)) drawn from head outputs (..., 2P) with standard-normal noise (..., P)."""
        return tanh_gaussian(head_output, noise)

    def policy_objective(
        self,
        critic: StackedMLP,
        heads: Tensor,
        log_pi_task: Tensor,
        noise: Tensor,
        obs: Tensor,
        one_hots: Tensor,
        alpha_task: Tensor,
        alpha_param: Tensor,
    ) -> tuple[Tensor, Tensor, Tensor]:
        """(policy_loss, E sum_k pi log pi(k|s), E sum_k pi log pi_param) of `losses.policy_loss`, all K.

        heads (K, B, 2P) and log pi(k|s) (K, B) carry the policies' gradients; noise (K, B, P) draws one
        x_k per head, which the twin critics (`critic`, built by `network`) score with frozen weights on
        (obs (B, .), one_hots[k] (K, K), x_k). The two expectations carry no gradients.
        """
        num_primitives, rows = log_pi_task.shape
        x, log_pi_param = tanh_gaussian(heads, noise)
        states = torch.cat(
            [obs.expand(num_primitives, rows, -1), one_hots[:, None, :].expand(num_primitives, rows, -1)], -1
        )
        flat = num_primitives * rows
        q = critic.frozen_min(states.reshape(flat, -1), x.reshape(flat, -1)).view(num_primitives, rows)
        weights = log_pi_task.exp()
        loss = (weights * (alpha_param * log_pi_param + alpha_task * log_pi_task - q)).sum(0).mean()
        expected_log_pi_task = (weights * log_pi_task).sum(0).mean().detach()
        return loss, expected_log_pi_task, (weights * log_pi_param).sum(0).mean().detach()

    def watch_optimizer(self, optimizer: torch.optim.Optimizer, networks: Iterable[StackedMLP]) -> None:
        """Hook what the networks need after each step of `optimizer`: nothing, they cache nothing."""
