"""Networks of the hybrid SAC: a stack of same-shaped MLPs, each stack one autograd node."""

from __future__ import annotations

import math
from collections.abc import Sequence

import torch
from torch import Tensor, nn

from maple_rl.learner.kernels import relu_backward_, relu_masked_rows, scalar_output

LOGIT_LIMIT = 10.0  # task-policy logits are clamped to +-10
LOG_STD_MIN, LOG_STD_MAX = -20.0, 2.0
HALF_LOG_TWO_PI = 0.5 * math.log(2.0 * math.pi)
FP32_ONEDNN_MIN_ROWS = 256  # fewer fp32 rows go through addmm (see `linear`)
CHUNK_ROWS = 5120  # frozen-critic rows per chunk: fewer, larger calls are faster (per-call cost dominates)
# oneDNN compiles a bf16 matmul kernel for every new shape (1-3 ms each), so row counts that vary
# from update to update are padded to a multiple of a step: the target's sampled-head rows (about
# B / K each) to 64, the frozen critics' minimum rows (0 to K x B) to 256, so that a few dozen shapes
# occur, each compiled once.
BF16_ROW_MULTIPLE = 64
FROZEN_ROW_MULTIPLE = 256


def linear(x: Tensor, weight_t: Tensor, bias: Tensor, relu: bool) -> Tensor:
    """x @ weight_t.T + bias, then ReLU if asked; on the CPU one oneDNN matmul with bias and ReLU fused.

    On the project CPUs a separate bias or ReLU pass over a (5120, 256) activation costs about as much
    as the bf16 matmul that produced it; oneDNN applies both while the output tile is in registers.
    In fp32 on fewer rows (acting, small batches) oneDNN's per-call setup dominates: 60-80 us for one
    row against 7-14 us for addmm.
    """
    cpu = x.device.type == "cpu" and torch.backends.mkldnn.is_available()
    fast_dtype = x.dtype == torch.bfloat16 or (x.dtype == torch.float32 and len(x) >= FP32_ONEDNN_MIN_ROWS)
    if cpu and fast_dtype and not torch.compiler.is_compiling():  # under torch.compile, inductor decides
        return torch.ops.mkldnn._linear_pointwise(x, weight_t, bias, "relu" if relu else "none", [], "")
    out = torch.addmm(bias, x, weight_t.T)
    return out.relu_() if relu else out


def padded_rows(rows: Tensor, dtype: torch.dtype, multiple: int = BF16_ROW_MULTIPLE) -> Tensor:
    """The row index `rows`, its first entry repeated to a multiple of `multiple` entries in bf16."""
    padding = -len(rows) % multiple if dtype == torch.bfloat16 else 0
    return torch.cat([rows, rows[:1].expand(padding)])


class MemberWeights:
    """A StackedMLP's parameters in one compute dtype, stacked and cut into per-member matrices.

    `stacked[layer]` holds all members' (n, in, out) weights, `w_t[layer][m]` member m's (out, in)
    transpose (a view, as the fused linear takes it), `b[layer][m]` its (out,) bias. StackedMLP builds
    one per dtype and weight version and reuses it, so an update converts and slices each weight once,
    not once per call (which cost about 0.5 ms of a 25 ms update on the project CPUs).
    """

    def __init__(self, params: Sequence[Tensor], dtype: torch.dtype) -> None:
        num_layers = len(params) // 2
        self.dtype, self.num_layers, self.num_members = dtype, num_layers, len(params[0])
        self.stacked = [p.detach().to(dtype) for p in params[:num_layers]]  # (n, in, out) per layer
        self.w_t = [[w.T for w in layer.unbind(0)] for layer in self.stacked]
        self.b = [p.detach()[:, 0].to(dtype).unbind(0) for p in params[num_layers:]]


class StackedMLPFunction(torch.autograd.Function):
    """All members of a StackedMLP as one autograd node with a hand-written backward.

    Forward keeps each layer's input (post-ReLU activations, in the compute dtype); backward masks the
    incoming gradient with it and sums it into the bias gradient in one pass (`kernels.relu_backward_`;
    fp32 sums), forms weight gradients with one matmul per member and layer, and all members' input
    gradients with one batched matmul per layer. Only what is needed is computed: no weight gradients
    for frozen weights, no input gradient for data. `constants` (one tensor per member, or None) are
    rows evaluated in the same matmuls after x's rows but without gradients, as separate outputs: the
    rows the Q target needs, riding along with the policy's (a matmul call costs 20-40 us regardless
    of its rows).
    """

    @staticmethod
    def forward(
        ctx, x: Tensor, mw: MemberWeights, constants: Sequence[Tensor] | None, *params: Tensor
    ) -> tuple:
        num_layers, shared = mw.num_layers, x.dim() == 2
        x_c = x.detach().to(mw.dtype)
        inputs, outputs = [], []  # inputs: every layer's input, member after member
        for m in range(mw.num_members):
            h = x_c if shared else x_c[m]
            if constants is not None:
                h = torch.cat([h, constants[m].to(mw.dtype)])
            for layer in range(num_layers):
                inputs.append(h)
                h = linear(h, mw.w_t[layer][m], mw.b[layer][m], relu=layer < num_layers - 1)
            outputs.append(h)
        ctx.save_for_backward(*inputs)
        rows, dtype = x.shape[-2], params[0].dtype  # fp32 outputs for fp32 weights
        ctx.mw, ctx.shared, ctx.x_dtype, ctx.rows = mw, shared, x.dtype, rows
        if constants is None:
            return torch.stack(outputs).to(dtype)
        constant_outputs = [out[rows:].to(dtype) for out in outputs]
        ctx.mark_non_differentiable(*constant_outputs)
        return torch.stack([out[:rows] for out in outputs]).to(dtype), *constant_outputs

    @staticmethod
    def backward(ctx, grad_out: Tensor, *_constant_grads: Tensor) -> tuple:
        mw, inputs = ctx.mw, [h[: ctx.rows] for h in ctx.saved_tensors]
        num_layers = mw.num_layers
        need_x, need = ctx.needs_input_grad[0], ctx.needs_input_grad[3:]
        need_w, need_b = need[:num_layers], need[num_layers:]
        needed = [layer for layer in range(num_layers) if need_w[layer] or need_b[layer]]
        lowest = 0 if need_x else min(needed, default=num_layers)
        device = grad_out.device
        shapes = [w.shape for w in mw.stacked]
        grad_w = [torch.empty(shape, device=device) if need_w[i] else None for i, shape in enumerate(shapes)]
        grad_w_members = [g.unbind(0) if g is not None else None for g in grad_w]
        grad_b = [
            torch.empty(n, 1, d_out, device=device) if need_b[i] else None
            for i, (n, _, d_out) in enumerate(shapes)
        ]
        grad_b_rows = [g[:, 0].unbind(0) if g is not None else None for g in grad_b]
        g = grad_out.to(mw.dtype).contiguous()  # (n, B, out): layer after layer, all members per matmul
        if need_b[-1]:
            for m in range(mw.num_members):
                grad_b_rows[-1][m].copy_(grad_out[m].sum(0))
        x_grad = None
        for layer in range(num_layers - 1, lowest - 1, -1):
            h_in = [inputs[m * num_layers + layer] for m in range(mw.num_members)]
            if need_w[layer]:
                for m in range(mw.num_members):
                    grad_w_members[layer][m].copy_(torch.mm(h_in[m].T, g[m]))
            if layer == lowest and not need_x:
                break
            g = torch.bmm(g, mw.stacked[layer].transpose(1, 2))  # the members' input gradients at once
            if layer > lowest:  # h_in > 0 is where the ReLU below passed the gradient
                for m in range(mw.num_members):
                    bias_grad = grad_b_rows[layer - 1][m] if need_b[layer - 1] else None
                    relu_backward_(g[m], h_in[m], bias_grad)
            else:
                x_grad = (g.sum(0) if ctx.shared else g).to(ctx.x_dtype)
        return (x_grad, None, None, *grad_w, *grad_b)


class StackedMLP(nn.Module):
    """`num_members` independent ReLU MLPs of one shape, stored as stacked weights (n, in, out).

    One call evaluates all members as one autograd node (`StackedMLPFunction`): the K parameter-policy
    heads or the twin Q functions cost one fused matmul per member and layer and one hand-written
    backward. `compute_dtype` bf16 is mixed precision as torch.autocast does it (fp32 weights, gradients
    and outputs; matmuls and activations in bf16, accumulating in fp32). Outputs and gradients are
    rounded to bf16 before the cast back; over a 1024-row batch these rounding errors average out
    (losses within 1e-4 and gradients within cosine 0.9999 of fp32, tests).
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
        self._member_weights: dict[torch.dtype, tuple[tuple, MemberWeights]] = {}
        self._weight_updates = 0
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

    def forward(self, x: Tensor, dtype: torch.dtype | None = None) -> Tensor:
        """(n, B, out) for x of shape (B, in) (shared) or (n, B, in)."""
        if not torch.is_grad_enabled():  # no autograd node to build: the members one after another
            members = range(len(self.weights[0]))
            return torch.stack([self.forward_member(m, x if x.dim() == 2 else x[m], dtype) for m in members])
        return StackedMLPFunction.apply(x, self.member_weights(dtype), None, *self.weights, *self.biases)

    def forward_with_constants(self, x: Tensor, constants: Sequence[Tensor]) -> tuple[Tensor, list[Tensor]]:
        """((n, B, out) for x as in forward, [(C_m, out) for member m on constants[m] (C_m, in)]); the
        second part without gradients, computed in the same matmul calls as the first."""
        if len(constants) != len(self.weights[0]):
            raise ValueError(
                f"forward_with_constants needs one constant input per member, got {len(constants)}"
            )
        if not torch.is_grad_enabled():
            constant_outputs = [self.forward_member(m, c) for m, c in enumerate(constants)]
            return self(x), constant_outputs
        out, *constant_outputs = StackedMLPFunction.apply(
            x, self.member_weights(), constants, *self.weights, *self.biases
        )
        return out, constant_outputs

    @torch.no_grad()
    def frozen_min(self, prefix: Tensor, x: Tensor) -> tuple[Tensor, Tensor]:
        """((B,) min over the members of their one output on concat(prefix, x), each (B, .), and (B, x_dim)
        its gradient with respect to x), the weights frozen (the twin critics on the policy path).

        A row's gradient reaches x only through the member that gave its minimum, so after evaluating
        every member on every row, each member backpropagates only its own minimum rows (about half of
        them), and its first layer only into the x columns. With one output per row, that gradient does
        not depend on the loss: it is formed here, in row chunks of CHUNK_ROWS, and no activations are
        kept (`policy_objective.PolicyObjective` applies it).
        """
        if self.weights[-1].shape[-1] != 1:
            raise ValueError("frozen_min needs members with one output")
        mw, x_dim = self.member_weights(), x.shape[-1]
        num_layers = mw.num_layers
        inputs = torch.cat([prefix.to(mw.dtype), x.to(mw.dtype)], dim=-1)
        values = torch.empty(
            len(x), dtype=torch.promote_types(self.weights[0].dtype, torch.float32), device=x.device
        )
        x_grad = torch.empty_like(x)
        for start in range(0, len(x), CHUNK_ROWS):
            chunk = slice(start, start + CHUNK_ROWS)
            hidden, outputs = [], []  # hidden[m][l]: member m's layer-l input
            for m in range(mw.num_members):
                h = [inputs[chunk]]
                for layer in range(num_layers - 1):
                    h.append(linear(h[layer], mw.w_t[layer][m], mw.b[layer][m], relu=True))
                outputs.append(scalar_output(h[-1], mw.w_t[-1][m][0], mw.b[-1][m]))
                hidden.append(h)
            values[chunk], minimum = torch.stack(outputs).min(dim=0)
            for m, h in enumerate(hidden):
                rows = (minimum == m).nonzero().squeeze(1)
                if len(rows) == 0:
                    continue
                padded = padded_rows(rows, mw.dtype, FROZEN_ROW_MULTIPLE)
                g = relu_masked_rows(h[-1], padded, mw.w_t[-1][m][0])  # d out / d (last pre-ReLU)
                for layer in range(num_layers - 2, -1, -1):
                    g = torch.mm(g, mw.w_t[layer][m] if layer else mw.w_t[0][m][:, -x_dim:])
                    if layer > 0:
                        relu_backward_(g, h[layer], rows=padded)
                x_grad[start + rows] = g[: len(rows)].to(x.dtype)
        return values.to(self.weights[0].dtype), x_grad

    @torch.no_grad()
    def forward_member(self, member: int, x: Tensor, dtype: torch.dtype | None = None) -> Tensor:
        """(B, out) in the weights' dtype: member `member` alone on x (B, in), without gradients,
        computed in `dtype` (by default the compute dtype)."""
        mw = self.member_weights(dtype)
        h = x.to(mw.dtype)
        for layer in range(mw.num_layers):
            h = linear(h, mw.w_t[layer][member], mw.b[layer][member], relu=layer < mw.num_layers - 1)
        return h.to(self.weights[0].dtype)

    def member_weights(self, dtype: torch.dtype | None = None) -> MemberWeights:
        """The parameters in `dtype` (default: the compute dtype) cut per member, rebuilt only when a
        parameter changed: in-place ops bump its version counter; fused optimizers and writes through
        `.data` do not, so after those call `weights_changed` (HybridSAC does after each Adam step)."""
        dtype = dtype or self.compute_dtype
        params = [*self.weights, *self.biases]
        if torch.compiler.is_compiling():  # inductor traces the casts and slices itself
            return MemberWeights(params, dtype)
        key = (self._weight_updates, *(p._version for p in params), *(p.data_ptr() for p in params))
        cached = self._member_weights.get(dtype)
        if cached is None or cached[0] != key:
            cached = self._member_weights[dtype] = (key, MemberWeights(params, dtype))
        return cached[1]

    def weights_changed(self) -> None:
        """Drop the cached `member_weights` (call after an optimizer step that bypasses version counters)."""
        self._weight_updates += 1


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
