"""The stacked MLPs on the CPU machinery: one autograd node per call, oneDNN matmuls, numba passes.

`FusedStackedMLP` computes what `networks.StackedMLP` computes (tests/test_learner.py holds them to
the reference), faster on a CPU, where an update at MAPLE's sizes is bound by the fixed cost of each
operation and by memory passes, not by FLOPs (docs/performance.md#learner-the-update):
- all members of one call are one autograd node with a hand-written backward (`StackedMLPFunction`);
- each layer is one oneDNN matmul with bias and ReLU fused (`linear`);
- rows that ride along without gradients share the matmul calls of the rows with gradients;
- row counts that vary from update to update are padded in bf16, because oneDNN compiles a kernel for
  every new shape (`padded_rows`);
- weights are cast to the compute dtype and cut per member once per weight version (`weight_cache`);
- bf16 compute is mixed precision as torch.autocast does it, written out as casts: fp32 weights,
  gradients and outputs; matmuls and activations in bf16, accumulating in fp32.
"""

from __future__ import annotations

from collections.abc import Sequence

import torch
from torch import Tensor

from maple_rl.learner.cpu.relu import relu_backward_, relu_masked_rows, scalar_output
from maple_rl.learner.cpu.weight_cache import MemberWeights, WeightCache
from maple_rl.learner.networks import StackedMLP

FP32_ONEDNN_MIN_ROWS = 256  # fewer fp32 rows go through addmm (see `linear`)
FP32_BLAS_MIN_OUT = 128  # fp32 layers with this many outputs or more go through addmm too
CHUNK_ROWS = 5120  # frozen-critic rows per chunk: fewer, larger calls are faster (per-call cost dominates)
# Row counts that vary from update to update are padded to a multiple of a step, so that a few dozen
# shapes occur, each met by oneDNN once: oneDNN keeps a primitive for every shape it has seen (in
# memory, in both dtypes) and compiles a kernel for each in bf16. The target's sampled-head rows
# (about B / K each, through oneDNN in both dtypes) to 64; the frozen critics' minimum rows (0 to
# K x B; their backward reaches oneDNN only in bf16, fp32 `mm` goes to the BLAS) to 256 in bf16.
CONSTANT_ROW_MULTIPLE = 64
FROZEN_ROW_MULTIPLE = 256


def linear(x: Tensor, weight_t: Tensor, bias: Tensor, relu: bool) -> Tensor:
    """x @ weight_t.T + bias, then ReLU if asked; on the CPU often one oneDNN matmul, bias and ReLU fused.

    A separate bias or ReLU pass over a large activation costs about as much as the bf16 matmul that
    produced it; oneDNN applies both while the output tile is in registers. In fp32 the BLAS (addmm)
    takes the rest: on fewer rows (acting, small batches), where oneDNN's per-call setup dominates, and
    on wide outputs, where its sgemm beats oneDNN's fp32 inner product by more than the extra passes
    cost, most at two threads (docs/performance.md#acting, #learner-the-update).
    """
    cpu = x.device.type == "cpu" and torch.backends.mkldnn.is_available()
    fp32_onednn = len(x) >= FP32_ONEDNN_MIN_ROWS and len(weight_t) < FP32_BLAS_MIN_OUT
    fast_dtype = x.dtype == torch.bfloat16 or (x.dtype == torch.float32 and fp32_onednn)
    if cpu and fast_dtype and not torch.compiler.is_compiling():  # under torch.compile, inductor decides
        return torch.ops.mkldnn._linear_pointwise(x, weight_t, bias, "relu" if relu else "none", [], "")
    out = torch.addmm(bias, x, weight_t.T)
    return out.relu_() if relu else out


def member_products(g: Tensor, weights: Tensor) -> Tensor:
    """(n, B, in): g (n, B, out) times each member's weights (n, in, out) transposed, g[m] @ weights[m].T.

    In bf16 one bmm (oneDNN's, measured on AMX). In fp32 one BLAS matmul per member, each split over
    all threads: the BLAS's bmm splits the members between the threads, unevenly where they do not
    divide (5 heads on 2), and is several times slower for one output.
    """
    if g.dtype == torch.bfloat16:
        return torch.bmm(g, weights.transpose(1, 2))
    out = g.new_empty(*g.shape[:2], weights.shape[1])
    for m in range(len(g)):
        torch.mm(g[m], weights[m].T, out=out[m])
    return out


def padded_rows(rows: Tensor, multiple: int) -> Tensor:
    """`rows` (a row index or a matrix), its first row repeated to a multiple of `multiple` rows."""
    padding = -len(rows) % multiple
    return torch.cat([rows, rows[:1].expand(padding, *rows.shape[1:])])


class StackedMLPFunction(torch.autograd.Function):
    """All members of a FusedStackedMLP as one autograd node with a hand-written backward.

    Forward keeps each layer's input (post-ReLU activations, in the compute dtype); backward masks the
    incoming gradient with it and sums it into the bias gradient in one pass (`relu.relu_backward_`;
    fp32 sums), forms weight gradients with one matmul per member and layer, and all members' input
    gradients with one batched matmul per layer. Only what is needed is computed: no weight gradients
    for frozen weights, no input gradient for data. `constants` (one tensor per member, or None) are
    rows evaluated in the same matmuls after x's rows but without gradients, as separate outputs: the
    rows the Q target needs, riding along with the policy's, since a matmul call's fixed cost does not
    depend on its rows (docs/performance.md#learner-the-update).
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
            g = member_products(g, mw.stacked[layer])  # the members' input gradients
            if layer > lowest:  # h_in > 0 is where the ReLU below passed the gradient
                for m in range(mw.num_members):
                    bias_grad = grad_b_rows[layer - 1][m] if need_b[layer - 1] else None
                    relu_backward_(g[m], h_in[m], bias_grad)
            else:
                x_grad = (g.sum(0) if ctx.shared else g).to(ctx.x_dtype)
        return (x_grad, None, None, *grad_w, *grad_b)


class FusedStackedMLP(StackedMLP):
    """`networks.StackedMLP` computed by the CPU machinery, in `compute_dtype` (fp32 or bf16).

    Outputs and gradients are rounded to bf16 before the cast back; over a 1024-row batch these
    rounding errors average out (docs/performance.md#learner-the-update, Agreement).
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
        super().__init__(num_members, in_dim, out_dim, hidden_size, num_layers, last_init, compute_dtype)
        self.weight_cache = WeightCache()

    def forward(self, x: Tensor) -> Tensor:
        """(n, B, out) for x of shape (B, in) (shared) or (n, B, in), as one autograd node."""
        return self._every_member(x, self.compute_dtype)

    def forward_with_constants(self, x: Tensor, constants: Sequence[Tensor]) -> tuple[Tensor, list[Tensor]]:
        """As `StackedMLP.forward_with_constants`, the constant rows in the same matmul calls as x's."""
        if not torch.is_grad_enabled():
            return super().forward_with_constants(x, constants)
        self._check_constants(constants)
        padded = [padded_rows(constant, CONSTANT_ROW_MULTIPLE) for constant in constants]
        out, *constant_outputs = StackedMLPFunction.apply(
            x, self.member_weights(), padded, *self.weights, *self.biases
        )
        return out, [output[: len(rows)] for output, rows in zip(constant_outputs, constants, strict=True)]

    @torch.no_grad()
    def frozen_min_with_x_grad(self, prefix: Tensor, x: Tensor) -> tuple[Tensor, Tensor]:
        """((B,) min over the members of their one output on concat(prefix, x), each (B, .), and (B, x_dim)
        its gradient with respect to x), the weights frozen (the twin critics on the policy path).

        A row's gradient reaches x only through the member that gave its minimum, so after evaluating
        every member on every row, each member backpropagates only its own minimum rows (about half of
        them), and its first layer only into the x columns. With one output per row, that gradient does
        not depend on the loss: it is formed here, in row chunks of CHUNK_ROWS, and no activations are
        kept (`policy_objective.PolicyObjective` applies it).
        """
        if self.weights[-1].shape[-1] != 1:
            raise ValueError("frozen_min_with_x_grad needs members with one output")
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
                padded = padded_rows(rows, FROZEN_ROW_MULTIPLE if mw.dtype == torch.bfloat16 else 1)
                g = relu_masked_rows(h[-1], padded, mw.w_t[-1][m][0])  # d out / d (last pre-ReLU)
                for layer in range(num_layers - 2, -1, -1):
                    g = torch.mm(g, mw.w_t[layer][m] if layer else mw.w_t[0][m][:, -x_dim:])
                    if layer > 0:
                        relu_backward_(g, h[layer], rows=padded)
                x_grad[start + rows] = g[: len(rows)].to(x.dtype)
        return values.to(self.weights[0].dtype), x_grad

    @torch.no_grad()
    def forward_member(self, member: int, x: Tensor) -> Tensor:
        """(B, out): member `member` alone on x (B, in), without gradients."""
        return self._member(member, x, self.compute_dtype)

    @torch.no_grad()
    def act_outputs(self, x: Tensor, member: int | None = None) -> Tensor:
        """As `StackedMLP.act_outputs`, in fp32 whatever the compute dtype: on the few rows of acting,
        bf16 casts cost more than they save."""
        if member is None:
            return self._every_member(x, torch.float32)
        return self._member(member, x, torch.float32)

    def member_weights(self, dtype: torch.dtype | None = None) -> MemberWeights:
        """The parameters in `dtype` (default: the compute dtype) cut per member, from the weight cache."""
        return self.weight_cache.get([*self.weights, *self.biases], dtype or self.compute_dtype)

    def weights_changed(self) -> None:
        """Drop the cached `member_weights` (call after an optimizer step that bypasses version counters)."""
        self.weight_cache.invalidate()

    def _every_member(self, x: Tensor, dtype: torch.dtype) -> Tensor:
        """(n, B, out) computed in `dtype`: one autograd node, or without gradients member after member."""
        if not torch.is_grad_enabled():  # no autograd node to build
            members = range(len(self.weights[0]))
            return torch.stack([self._member(m, x if x.dim() == 2 else x[m], dtype) for m in members])
        return StackedMLPFunction.apply(x, self.member_weights(dtype), None, *self.weights, *self.biases)

    @torch.no_grad()
    def _member(self, member: int, x: Tensor, dtype: torch.dtype) -> Tensor:
        """(B, out) in the weights' dtype: member `member` on x (B, in), computed in `dtype`."""
        mw = self.member_weights(dtype)
        h = x.to(mw.dtype)
        for layer in range(mw.num_layers):
            h = linear(h, mw.w_t[layer][member], mw.b[layer][member], relu=layer < mw.num_layers - 1)
        return h.to(self.weights[0].dtype)
