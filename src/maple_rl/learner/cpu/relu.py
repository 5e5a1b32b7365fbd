"""The ReLU backward of the stacked MLPs as single fused passes over bf16 (numba), with torch as fallback.

torch's bf16 elementwise kernels are slow on the CPU: masking a gradient with `threshold_backward`
and summing it into a bias gradient take several times as long as a copy of the same tensor
(docs/performance.md#learner-the-update). Masking is a comparison of 16-bit patterns, so these
kernels do it on the raw bits and add the bias gradient's fp32 column sums in the same pass, at about
the cost of a copy. The frozen critics backpropagate only some rows of an activation
(`FusedStackedMLP.frozen_min_with_x_grad`), so the masks can read the activation through a row index
instead of a gathered copy. Other dtypes and devices use torch's kernels: same values, the sums in
another order.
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
def _numba_kernels() -> tuple:
    """(mask_in_place, scalar_output, masked_rows), compiled on first use (cached on disk by numba)."""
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


def _bits(tensor: Tensor) -> np.ndarray:
    return tensor.view(torch.uint16).numpy()


def _fused(*tensors: Tensor) -> bool:
    """Whether the numba kernels apply: contiguous bf16 CPU matrices."""
    return all(t.device.type == "cpu" and t.dtype == torch.bfloat16 and t.is_contiguous() for t in tensors)


def relu_backward_(
    grad: Tensor, activation: Tensor, bias_grad: Tensor | None = None, rows: Tensor | None = None
) -> Tensor:
    """Zero `grad` (B, n) in place where the post-ReLU `activation` is 0 (row i of grad against row
    rows[i] of activation, if given); if given, write the result's column sums to `bias_grad` (n,),
    fp32. Returns `grad`."""
    if _fused(grad, activation) and (bias_grad is None or bias_grad.is_contiguous()):
        mask_in_place, _, _ = _numba_kernels()
        sums = NO_SUMS if bias_grad is None else bias_grad.numpy()
        mask_in_place(_bits(grad), _bits(activation), ALL_ROWS if rows is None else rows.numpy(), sums)
        return grad
    activation = activation if rows is None else activation[rows]
    torch.ops.aten.threshold_backward.grad_input(grad, activation, 0, grad_input=grad)
    if bias_grad is not None:
        bias_grad.copy_(grad.sum(0, dtype=torch.float32))
    return grad


def scalar_output(activation: Tensor, weight: Tensor, bias: Tensor) -> Tensor:
    """A one-output last layer, activation (B, n) @ weight (n,) + bias, as (B,) in at least fp32
    (the bf16 kernel accumulates in fp32 and does not round to bf16)."""
    if _fused(activation, weight) and bias.numel() == 1:
        out = torch.empty(len(activation), device=activation.device)
        _numba_kernels()[1](_bits(activation), _bits(weight), float(bias), out.numpy())
        return out
    dtype = torch.promote_types(activation.dtype, torch.float32)
    return torch.addmv(bias.to(dtype), activation.to(dtype), weight.to(dtype))


def relu_masked_rows(activation: Tensor, rows: Tensor, weight: Tensor) -> Tensor:
    """(len(rows), n): `weight` (n,) where the post-ReLU activation[rows[i]] is positive, else 0; the
    gradient of a one-output last layer at its input, for those rows."""
    if _fused(activation, weight):
        out = torch.empty(len(rows), activation.shape[1], dtype=activation.dtype, device=activation.device)
        _numba_kernels()[2](_bits(activation), rows.numpy(), _bits(weight), _bits(out))
        return out
    selected = activation[rows]
    return torch.ops.aten.threshold_backward(weight.expand_as(selected), selected, 0)
