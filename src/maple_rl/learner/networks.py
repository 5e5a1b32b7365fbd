"""Networks of the hybrid SAC in plain torch: a stack of same-shaped MLPs, and the Gaussian heads' helpers."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor, nn

LOGIT_LIMIT = 10.0  # task-policy logits are clamped to +-10
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
HALF_LOG_TWO_PI = 0.5 * math.log(2.0 * math.pi)


class StackedMLP(nn.Module):
    """`num_members` independent ReLU MLPs of one shape, stored as stacked weights (n, in, out).

    The K parameter-policy heads are one stack, the twin Q functions another; one batched matmul per
    layer evaluates all members and autograd differentiates them. `compute_dtype` bf16 runs the matmuls
    under torch.autocast (fp32 weights, gradients and outputs). `learner.cpu.stacked.FusedStackedMLP`
    computes the same with the CPU machinery.
    """

    def __init__(
        self,
        num_members: int,
        in_dim: int,
        out_dim: int,
        hidden_size: int,
        num_layers: int,
        last_init: float,
        compute_dtype: torch.dtype = torch.float32,
    ) -> None:
        super().__init__()
        self.compute_dtype = compute_dtype
        sizes = [in_dim] + [hidden_size] * num_layers + [out_dim]
        self.weights = nn.ParameterList()
        self.biases = nn.ParameterList()
        for layer, (d_in, d_out) in enumerate(zip(sizes[:-1], sizes[1:], strict=True)):
            # rlkit's fanin_init reads size[0] of an (out, in) weight, so hidden bounds are 1/sqrt(out).
            bound = last_init if layer == num_layers else 1.0 / math.sqrt(d_out)
            weight = torch.empty(num_members, d_in, d_out).uniform_(-bound, bound)
            bias = torch.zeros(num_members, 1, d_out)
            if layer == num_layers:  # hidden biases start at 0, the output layer's like its weights
                bias.uniform_(-bound, bound)
            self.weights.append(nn.Parameter(weight))
            self.biases.append(nn.Parameter(bias))

    def forward(self, x: Tensor) -> Tensor:
        """(n, B, out) for x of shape (B, in) (shared) or (n, B, in)."""
        return self._layers(x, list(self.weights), list(self.biases))

    def forward_with_constants(self, x: Tensor, constants: Sequence[Tensor]) -> tuple[Tensor, list[Tensor]]:
        """((n, B, out) for x as in forward, [(C_m, out) for member m on constants[m] (C_m, in)]); the
        second part without gradients (the Q target's rows, evaluated along with the policy's)."""
        self._check_constants(constants)
        return self(x), [self.forward_member(m, constant) for m, constant in enumerate(constants)]

    def frozen_min(self, prefix: Tensor, x: Tensor) -> Tensor:
        """(B,) min over the members of their one output on concat(prefix, x), each (B, .); gradients
        reach x only, the weights frozen (the twin critics on the policy path)."""
        if self.weights[-1].shape[-1] != 1:
            raise ValueError("frozen_min needs members with one output")
        frozen = [p.detach() for p in (*self.weights, *self.biases)]
        num_layers = len(self.weights)
        outputs = self._layers(torch.cat([prefix, x], dim=-1), frozen[:num_layers], frozen[num_layers:])
        return outputs.min(dim=0).values.squeeze(-1)

    @torch.no_grad()
    def forward_member(self, member: int, x: Tensor) -> Tensor:
        """(B, out): member `member` alone on x (B, in), without gradients."""
        one = slice(member, member + 1)
        return self._layers(x, [w[one] for w in self.weights], [b[one] for b in self.biases])[0]

    @torch.no_grad()
    def act_outputs(self, x: Tensor, member: int | None = None) -> Tensor:
        """Outputs for acting, without gradients: every member's (n, B, out), or `member`'s alone (B, out)."""
        return self(x) if member is None else self.forward_member(member, x)

    def _check_constants(self, constants: Sequence[Tensor]) -> None:
        """Raise unless `constants` holds one input per member."""
        if len(constants) != len(self.weights[0]):
            raise ValueError(
                f"forward_with_constants needs one constant input per member, got {len(constants)}"
            )

    def _layers(self, x: Tensor, weights: list[Tensor], biases: list[Tensor]) -> Tensor:
        """The MLPs of these stacked weights and biases on x (B, in) or (n, B, in), as (n, B, out)."""
        h = x.expand(len(weights[0]), *x.shape) if x.dim() == 2 else x
        bf16 = self.compute_dtype == torch.bfloat16
        with torch.autocast(x.device.type, dtype=torch.bfloat16, enabled=bf16):
            for layer, (weight, bias) in enumerate(zip(weights, biases, strict=True)):
                h = torch.baddbmm(bias, h, weight)
                if layer < len(weights) - 1:
                    h = h.relu()
        return h.to(weights[0].dtype)


def split_gaussian(output: Tensor) -> tuple[Tensor, Tensor]:
    """(mean, clamped log-std) from a head output whose last dim is [mean (P), log-std (P)]."""
    mean, log_std = output.chunk(2, dim=-1)
    return mean, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)


def tanh_gaussian_log_prob(noise: Tensor, log_std: Tensor, pre_tanh: Tensor) -> Tensor:
    """log pi of tanh(pre_tanh), pre_tanh = mean + exp(log_std) * noise, summed over the last dim (all P).

    (pre_tanh - mean) / std is written as `noise`: the same value and the same gradients, without the
    rounding of the division. The tanh correction uses log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2u)).
    """
    gaussian = -0.5 * noise.square() - log_std - HALF_LOG_TWO_PI
    tanh_correction = 2.0 * (math.log(2.0) - pre_tanh - nn.functional.softplus(-2.0 * pre_tanh))
    return (gaussian - tanh_correction).sum(-1)
