"""The ReLU backward of the stacked MLPs as single fused passes over bf16 (numba), with torch as fallback.

torch's bf16 elementwise kernels are slow on the CPU: masking a (1024, 256) gradient with
`threshold_backward` takes 70-160 us, and summing it into a bias gradient another 15-50 us, against
about 20 us for a copy of the same tensor. Masking is a comparison of 16-bit patterns, so these
kernels do it on the raw bits and add the bias gradient's fp32 column sums in the same pass (about
20 us masked, 30 us with the sums). For a one-output last layer (the critics) one pass also forms the
output, a dot product per row, so the frozen critics read their last activation once, not twice.
Other dtypes and devices use torch's kernels: same values, the sums in another order.
"""

from __future__ import annotations

import functools

import numpy as np
import torch
from torch import Tensor

MAGNITUDE_BITS = 0x7FFF  # a bf16 is +-0 exactly when these bits are clear
NO_SUMS = np.empty(0, np.float32)  # mask_in_place's column_sums when no bias gradient is wanted


@functools.cache
def _numba_kernels() -> tuple:
    """(mask_in_place, output_and_mask), compiled on first use (cached on disk by numba)."""
    import numba

    @numba.njit(cache=True, nogil=True, boundscheck=False)
    def mask_in_place(grad: np.ndarray, activation: np.ndarray, column_sums: np.ndarray) -> None:
        rows, cols = grad.shape
        if len(column_sums) == 0:
            for r in range(rows):
                for c in range(cols):
                    if not activation[r, c] & MAGNITUDE_BITS:
                        grad[r, c] = 0
            return
        bits = np.empty(cols, np.uint32)  # one row's masked values as fp32 bit patterns
        values = bits.view(np.float32)
        column_sums[:] = 0.0
        for r in range(rows):
            for c in range(cols):
                kept = grad[r, c] if activation[r, c] & MAGNITUDE_BITS else np.uint16(0)
                grad[r, c] = kept
                bits[c] = np.uint32(kept) << np.uint32(16)  # bf16 -> fp32 is a 16-bit shift
            for c in range(cols):
                column_sums[c] += values[c]

    @numba.njit(cache=True, nogil=True, boundscheck=False, fastmath=True)
    def output_and_mask(
        activation: np.ndarray, weight: np.ndarray, bias: float, out: np.ndarray, mask: np.ndarray
    ) -> None:
        rows, cols = activation.shape
        bits = np.empty(cols, np.uint32)  # one row's activations as fp32 bit patterns
        values = bits.view(np.float32)
        weight_f32 = (weight.astype(np.uint32) << np.uint32(16)).view(np.float32)
        for r in range(rows):
            for c in range(cols):
                a = activation[r, c]
                mask[r, c] = weight[c] if a & MAGNITUDE_BITS else np.uint16(0)
                bits[c] = np.uint32(a) << np.uint32(16)
            total = np.float32(bias)
            for c in range(cols):  # fastmath: a vectorised sum, in a fixed order
                total += values[c] * weight_f32[c]
            out[r] = total

    return mask_in_place, output_and_mask


def _bits(tensor: Tensor) -> np.ndarray:
    return tensor.view(torch.uint16).numpy()


def _fused(*tensors: Tensor) -> bool:
    """Whether the numba kernels apply: contiguous bf16 CPU matrices."""
    return all(t.device.type == "cpu" and t.dtype == torch.bfloat16 and t.is_contiguous() for t in tensors)


def relu_backward_(grad: Tensor, activation: Tensor, bias_grad: Tensor | None = None) -> Tensor:
    """Zero `grad` (B, n) in place where the post-ReLU `activation` is 0; if given, write the result's
    column sums to `bias_grad` (n,), fp32. Returns `grad`."""
    if _fused(grad, activation) and (bias_grad is None or bias_grad.is_contiguous()):
        mask_in_place, _ = _numba_kernels()
        sums = NO_SUMS if bias_grad is None else bias_grad.numpy()
        mask_in_place(_bits(grad), _bits(activation), sums)
        return grad
    torch.ops.aten.threshold_backward.grad_input(grad, activation, 0, grad_input=grad)
    if bias_grad is not None:
        bias_grad.copy_(grad.sum(0, dtype=torch.float32))
    return grad


def scalar_output_and_relu_mask(activation: Tensor, weight: Tensor, bias: Tensor) -> tuple[Tensor, Tensor]:
    """A one-output last layer and its input gradient's pattern in one pass over `activation` (B, n):
    (activation @ weight + bias as (B,), at least fp32, and (B, n) `weight` (n,) where the post-ReLU
    activation is positive, else 0). The bf16 kernel accumulates in fp32 and does not round to bf16."""
    if _fused(activation, weight) and bias.numel() == 1:
        _, output_and_mask = _numba_kernels()
        out = torch.empty(len(activation), device=activation.device)
        mask = torch.empty_like(activation)
        output_and_mask(_bits(activation), _bits(weight), float(bias), out.numpy(), _bits(mask))
        return out, mask
    dtype = torch.promote_types(activation.dtype, torch.float32)
    out = torch.addmv(bias.to(dtype), activation.to(dtype), weight.to(dtype))
    return out, torch.ops.aten.threshold_backward(weight.expand_as(activation), activation, 0)
