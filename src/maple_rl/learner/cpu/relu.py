"""The ReLU backward of the stacked MLPs as single fused passes (numba, bf16 and fp32), torch as fallback.

torch's elementwise kernels are slow on the CPU at these sizes: masking a gradient with
`threshold_backward` and summing it into a bias gradient take several times as long as a copy of the
same tensor, and the frozen critics' masks would first gather a copy of the rows they read
(docs/performance.md#learner-the-update). These kernels mask and add the bias gradient's fp32 column
sums in the same pass, at about the cost of a copy; bf16 masking is a comparison of 16-bit patterns,
done on the raw bits. The frozen critics backpropagate only some rows of an activation
(`FusedStackedMLP.frozen_min_with_x_grad`), so the masks read the activation through a row index
instead of a gathered copy. Other dtypes, layouts and devices use torch's kernels: same values, the
sums in another order.
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from torch import Tensor

MAGNITUDE_BITS = 0x7FFF  # a bf16 is +-0 exactly when these bits are clear
NO_SUMS = np.empty(0, np.float32)  # mask_in_place's column_sums when no bias gradient is wanted
ALL_ROWS = np.empty(0, np.int64)  # a row index that means "row r is row r"


@functools.cache
def _bf16_kernels() -> tuple:
    """(mask_in_place, scalar_output, masked_rows) on raw bf16 bits, compiled on first use (cached on
    disk by numba)."""
    import numba

    @numba.njit(cache=True, nogil=True, boundscheck=False)
    def mask_in_place(
        grad: np.ndarray, activation: np.ndarray, rows: np.ndarray, column_sums: np.ndarray
    ) -> None:
        num_rows, cols = grad.shape
        if len(column_sums) == 0:
            for r in range(num_rows):
                a = r if len(rows) == 0 else rows[r]
                for c in range(cols):
                    if not activation[a, c] & MAGNITUDE_BITS:
                        grad[r, c] = 0
            return
        bits = np.empty(cols, np.uint32)  # one row's masked values as fp32 bit patterns
        values = bits.view(np.float32)
        column_sums[:] = 0.0
        for r in range(num_rows):
            a = r if len(rows) == 0 else rows[r]
            for c in range(cols):
                kept = grad[r, c] if activation[a, c] & MAGNITUDE_BITS else np.uint16(0)
                grad[r, c] = kept
                bits[c] = np.uint32(kept) << np.uint32(16)  # bf16 -> fp32 is a 16-bit shift
            for c in range(cols):
                column_sums[c] += values[c]

    @numba.njit(cache=True, nogil=True, boundscheck=False, fastmath=True)
    def scalar_output(activation: np.ndarray, weight: np.ndarray, bias: float, out: np.ndarray) -> None:
        num_rows, cols = activation.shape
        weight_f32 = (weight.astype(np.uint32) << np.uint32(16)).view(np.float32)
        bits = np.empty(cols, np.uint32)  # one row's activations as fp32 bit patterns
        values = bits.view(np.float32)
        for r in range(num_rows):
            for c in range(cols):
                bits[c] = np.uint32(activation[r, c]) << np.uint32(16)
            total = np.float32(bias)
            for c in range(cols):  # fastmath: a vectorised sum, in a fixed order
                total += values[c] * weight_f32[c]
            out[r] = total

    @numba.njit(cache=True, nogil=True, boundscheck=False)
    def masked_rows(activation: np.ndarray, rows: np.ndarray, weight: np.ndarray, out: np.ndarray) -> None:
        cols = activation.shape[1]
        for i in range(len(rows)):
            r = rows[i]  # a local: a load inside the loop below would stop its vectorisation
            for c in range(cols):
                out[i, c] = weight[c] if activation[r, c] & MAGNITUDE_BITS else np.uint16(0)

    return mask_in_place, scalar_output, masked_rows


@functools.cache
def _fp32_kernels() -> tuple:
    """(mask_in_place, scalar_output, masked_rows) on fp32, as `threshold_backward` masks: a gradient
    passes where the activation is not <= 0. Compiled on first use (cached on disk by numba)."""
    import numba

    @numba.njit(cache=True, nogil=True, boundscheck=False)
    def mask_in_place(
        grad: np.ndarray, activation: np.ndarray, rows: np.ndarray, column_sums: np.ndarray
    ) -> None:
        num_rows, cols = grad.shape
        sums = len(column_sums) > 0
        if sums:
            column_sums[:] = 0.0
        for r in range(num_rows):
            a = r if len(rows) == 0 else rows[r]
            for c in range(cols):
                kept = np.float32(0) if activation[a, c] <= 0 else grad[r, c]
                grad[r, c] = kept
                if sums:
                    column_sums[c] += kept

    @numba.njit(cache=True, nogil=True, boundscheck=False, fastmath=True)
    def scalar_output(activation: np.ndarray, weight: np.ndarray, bias: float, out: np.ndarray) -> None:
        num_rows, cols = activation.shape
        for r in range(num_rows):
            total = np.float32(0)
            for c in range(cols):  # fastmath: a vectorised sum, in a fixed order
                total += activation[r, c] * weight[c]
            out[r] = total + np.float32(bias)

    @numba.njit(cache=True, nogil=True, boundscheck=False)
    def masked_rows(activation: np.ndarray, rows: np.ndarray, weight: np.ndarray, out: np.ndarray) -> None:
        cols = activation.shape[1]
        for i in range(len(rows)):
            r = rows[i]  # a local: a load inside the loop below would stop its vectorisation
            for c in range(cols):
                out[i, c] = np.float32(0) if activation[r, c] <= 0 else weight[c]

    return mask_in_place, scalar_output, masked_rows


_COMPILERS = {torch.bfloat16: _bf16_kernels, torch.float32: _fp32_kernels}  # dtype -> its kernels


def _kernels(*tensors: Tensor) -> tuple | None:
    """The numba kernels for these tensors (contiguous CPU tensors, all bf16 or all fp32), else None."""
    dtype = tensors[0].dtype
    if not all(t.device.type == "cpu" and t.dtype == dtype and t.is_contiguous() for t in tensors):
        return None
    compiled = _COMPILERS.get(dtype)
    return None if compiled is None else compiled()


def _array(tensor: Tensor) -> np.ndarray:
    """The tensor's memory as numpy: raw 16-bit patterns for bf16 (numpy has no bf16), else its values."""
    return tensor.view(torch.uint16).numpy() if tensor.dtype == torch.bfloat16 else tensor.numpy()


def relu_backward_(
    grad: Tensor, activation: Tensor, bias_grad: Tensor | None = None, rows: Tensor | None = None
) -> Tensor:
    """Zero `grad` (B, n) in place where the post-ReLU `activation` is 0 (row i of grad against row
    rows[i] of activation, if given); if given, write the result's column sums to `bias_grad` (n,),
    fp32. Returns `grad`."""
    kernels = _kernels(grad, activation)
    if kernels is not None and (bias_grad is None or bias_grad.is_contiguous()):
        sums = NO_SUMS if bias_grad is None else bias_grad.numpy()
        kernels[0](_array(grad), _array(activation), ALL_ROWS if rows is None else rows.numpy(), sums)
        return grad
    activation = activation if rows is None else activation[rows]
    torch.ops.aten.threshold_backward.grad_input(grad, activation, 0, grad_input=grad)
    if bias_grad is not None:
        bias_grad.copy_(grad.sum(0, dtype=torch.float32))
    return grad


def scalar_output(activation: Tensor, weight: Tensor, bias: Tensor) -> Tensor:
    """A one-output last layer, activation (B, n) @ weight (n,) + bias, as (B,) in at least fp32
    (the bf16 kernel accumulates in fp32 and does not round to bf16)."""
    kernels = _kernels(activation, weight)
    if kernels is not None and bias.numel() == 1:
        out = torch.empty(len(activation), device=activation.device)
        kernels[1](_array(activation), _array(weight), float(bias), out.numpy())
        return out
    dtype = torch.promote_types(activation.dtype, torch.float32)
    return torch.addmv(bias.to(dtype), activation.to(dtype), weight.to(dtype))


def relu_masked_rows(activation: Tensor, rows: Tensor, weight: Tensor) -> Tensor:
    """(len(rows), n): `weight` (n,) where the post-ReLU activation[rows[i]] is positive, else 0; the
    gradient of a one-output last layer at its input, for those rows."""
    kernels = _kernels(activation, weight)
    if kernels is not None:
        out = torch.empty(len(rows), activation.shape[1], dtype=activation.dtype, device=activation.device)
        kernels[2](_array(activation), rows.numpy(), _array(weight), _array(out))
        return out
    selected = activation[rows]
    return torch.ops.aten.threshold_backward(weight.expand_as(selected), selected, 0)
