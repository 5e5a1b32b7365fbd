"""MAPLE's policy objective over every primitive, as one autograd node with hand-derived gradients.

Head k gives (mean, log-std) on state s; its parameters x = tanh(u), u = mean + exp(log-std) eps,
are scored by the frozen twin critics, and

    policy_loss = mean_s sum_k pi(k|s) (alpha_param log pi_param(x|s, k) + alpha_task log pi(k|s)
                                        - min Q(s, k, x))

with the pi-weighted expectations of log pi(k|s) and log pi_param for the temperature losses. As torch
operations these are some 60 elementwise kernels forward and backward on (K, B, P) tensors, each a
few microseconds of work and its call's fixed cost (docs/performance.md#learner-the-update). Here the
transcendental functions run as a few vectorised torch calls and the rest, sums and gradients
included, as two numba passes over contiguous fp32 CPU tensors; other dtypes run the same formulas
in torch. `kernels.PlainKernels.policy_objective` is the plain form autograd differentiates, and the
tests hold the two together.
"""

from __future__ import annotations

import functools
import math
from dataclasses import dataclass

import numpy as np
import torch
from torch import Tensor

from maple_rl.learner.networks import (
    HALF_LOG_TWO_PI,
    LOG_STD_MAX,
    LOG_STD_MIN,
    split_gaussian,
    tanh_gaussian_log_prob,
)

SOFTPLUS_THRESHOLD = 20.0  # torch's softplus returns its input above this
# Reordering and contraction for vectorised sums, but no assumption of finite values: exp(-2u)
# overflows to inf for u below about -44, where the pass takes -2u instead.
FAST_MATH = {"nsz", "arcp", "contract", "afn", "reassoc"}


@functools.cache
def _numba_kernels() -> tuple:
    """(log_prob_sums, objective), compiled on first use (cached on disk by numba)."""
    import numba

    f32 = np.float32  # fp32 arithmetic throughout, as torch's fp32 kernels; the three sums in fp64
    two, one, zero = f32(2.0), f32(1.0), f32(0.0)
    low, high, threshold = f32(LOG_STD_MIN), f32(LOG_STD_MAX), f32(SOFTPLUS_THRESHOLD)

    @numba.njit(cache=True, nogil=True, boundscheck=False, fastmath=FAST_MATH)
    def log_prob_sums(
        pre_tanh: np.ndarray,
        log1p_exp: np.ndarray,
        noise: np.ndarray,
        log_std: np.ndarray,
        constant: float,
        out: np.ndarray,
    ) -> None:
        half = f32(0.5)
        for r in range(len(out)):
            u_r, l_r, n_r, s_r = pre_tanh[r], log1p_exp[r], noise[r], log_std[r]
            total = -f32(constant)
            for j in range(len(u_r)):
                softplus = -two * u_r[j] if -two * u_r[j] > threshold else l_r[j]
                total += two * (u_r[j] + softplus) - half * n_r[j] * n_r[j] - s_r[j]
            out[r] = total

    @numba.njit(cache=True, nogil=True, boundscheck=False, fastmath=FAST_MATH)
    def objective(
        weights: np.ndarray,
        log_pi_task: np.ndarray,
        log_pi_param: np.ndarray,
        q: np.ndarray,
        x: np.ndarray,
        std: np.ndarray,
        noise: np.ndarray,
        q_x_grad: np.ndarray,
        head_output: np.ndarray,
        alpha_task: float,
        alpha_param: float,
        scale: float,
        grad_log_pi_task: np.ndarray,
        grad_output: np.ndarray,
    ) -> tuple[float, float, float]:
        a_task, a_param, c = f32(alpha_task), f32(alpha_param), f32(scale)
        loss = expected_log_pi_task = expected_log_pi_param = 0.0
        for r in range(len(weights)):
            w = weights[r]
            term = a_param * log_pi_param[r] + a_task * log_pi_task[r] - q[r]
            loss += w * term
            expected_log_pi_task += w * log_pi_task[r]
            expected_log_pi_param += w * log_pi_param[r]
            grad_log_pi_task[r] = c * w * (term + a_task)  # d w / d log pi(k|s) = w
            g_log_pi_param, g_q = c * w * a_param, -c * w
            x_r, s_r, n_r, q_r, h_r, g_r = x[r], std[r], noise[r], q_x_grad[r], head_output[r], grad_output[r]
            dims = len(x_r)
            for j in range(dims):
                # d log pi_param / d u = 2 tanh(u) = 2 x; d x / d u = 1 - x^2
                g_u = g_log_pi_param * two * x_r[j] + g_q * q_r[j] * (one - x_r[j] * x_r[j])
                g_r[j] = g_u
                raw = h_r[dims + j]  # the log-std before its clamp, which passes no gradient outside
                g_r[dims + j] = g_u * s_r[j] * n_r[j] - g_log_pi_param if low <= raw <= high else zero
        return scale * loss, scale * expected_log_pi_task, scale * expected_log_pi_param

    return log_prob_sums, objective


def _fused(*tensors: Tensor) -> bool:
    """Whether the numba passes apply: contiguous fp32 CPU tensors."""
    return all(t.device.type == "cpu" and t.dtype == torch.float32 and t.is_contiguous() for t in tensors)


def _rows(tensor: Tensor, width: int | None = None) -> np.ndarray:
    """A contiguous tensor as a numpy array of rows (width columns) or, without width, one flat row."""
    return tensor.view(-1, width).numpy() if width else tensor.view(-1).numpy()


@dataclass
class TanhGaussianSample:
    """x = tanh(mean + std * noise) drawn from head outputs, with what the objective's gradients need."""

    x: Tensor  # (..., P)
    log_prob: Tensor  # (...,) log pi_param(x), the tanh correction included
    std: Tensor  # (..., P) exp(log-std), the log-std clamped


@torch.no_grad()
def tanh_gaussian_sample(output: Tensor, noise: Tensor) -> TanhGaussianSample:
    """The reparameterised sample of head outputs (..., 2P) [mean, log-std] for standard-normal noise
    (..., P), without gradients (`PolicyObjective` differentiates it)."""
    mean, log_std = split_gaussian(output)
    std = log_std.exp()
    pre_tanh = torch.addcmul(mean, std, noise)
    if _fused(pre_tanh, noise, log_std):
        dims = pre_tanh.shape[-1]
        log1p_exp = (pre_tanh * -2.0).exp_().log1p_()  # softplus(-2u) below the threshold
        log_prob = torch.empty(pre_tanh.shape[:-1], device=pre_tanh.device)
        constant = dims * (HALF_LOG_TWO_PI + 2.0 * math.log(2.0))
        arrays = [_rows(t, dims) for t in (pre_tanh, log1p_exp, noise, log_std)]
        _numba_kernels()[0](*arrays, constant, _rows(log_prob))
    else:
        log_prob = tanh_gaussian_log_prob(noise, log_std, pre_tanh)
    return TanhGaussianSample(pre_tanh.tanh_(), log_prob, std)


class PolicyObjective(torch.autograd.Function):
    """(policy_loss, E[log pi(k|s)], E[log pi_param]) of one update from head outputs (K, B, 2P) and
    log pi(k|s) (K, B), with the sample drawn from them, the critics' min Q (K, B) at its x and that
    min's gradient with respect to x (K, B, P). The loss is a scalar, so its gradients are formed in
    forward and backward scales them; the two expectations carry none (the temperature losses detach
    them).
    """

    @staticmethod
    def forward(
        ctx,
        head_output: Tensor,
        log_pi_task: Tensor,
        noise: Tensor,
        sample: TanhGaussianSample,
        q: Tensor,
        q_x_grad: Tensor,
        alpha_task: Tensor,
        alpha_param: Tensor,
    ) -> tuple[Tensor, Tensor, Tensor]:
        log_pi_task = log_pi_task.contiguous()  # (K, B), often a transposed view of the task policy's (B, K)
        weights, scale = log_pi_task.exp(), 1.0 / log_pi_task.shape[-1]
        tensors = (
            weights,
            log_pi_task,
            sample.log_prob,
            q,
            sample.x,
            sample.std,
            noise,
            q_x_grad,
            head_output,
        )
        if _fused(*tensors):
            dims = noise.shape[-1]
            grad_log_pi_task, grad_output = torch.empty_like(log_pi_task), torch.empty_like(head_output)
            arrays = [_rows(t, None if t.shape == log_pi_task.shape else t.shape[-1]) for t in tensors]
            sums = _numba_kernels()[1](
                *arrays,
                float(alpha_task),
                float(alpha_param),
                scale,
                _rows(grad_log_pi_task),
                _rows(grad_output, 2 * dims),
            )
            loss, expected_log_pi_task, expected_log_pi_param = (torch.tensor(value) for value in sums)
        else:
            term = alpha_param * sample.log_prob + alpha_task * log_pi_task - q
            loss = (weights * term).sum() * scale
            expected_log_pi_task = (weights * log_pi_task).sum() * scale
            expected_log_pi_param = (weights * sample.log_prob).sum() * scale
            grad_log_pi_task = scale * weights * (term + alpha_task)
            g_log_pi_param, g_q = (scale * alpha_param * weights)[..., None], (-scale * weights)[..., None]
            x, raw_log_std = sample.x, head_output.chunk(2, dim=-1)[1]
            g_u = 2.0 * g_log_pi_param * x + g_q * q_x_grad * (1.0 - x.square())  # d/du: 2 tanh(u), 1 - x^2
            inside = (raw_log_std >= LOG_STD_MIN) & (raw_log_std <= LOG_STD_MAX)
            grad_output = torch.cat([g_u, (g_u * sample.std * noise - g_log_pi_param) * inside], dim=-1)
        ctx.save_for_backward(grad_output, grad_log_pi_task)
        ctx.mark_non_differentiable(expected_log_pi_task, expected_log_pi_param)
        return loss, expected_log_pi_task, expected_log_pi_param

    @staticmethod
    def backward(ctx, grad_loss: Tensor, *_expectation_grads: Tensor) -> tuple:
        grad_output, grad_log_pi_task = ctx.saved_tensors
        return grad_loss * grad_output, grad_loss * grad_log_pi_task, *([None] * 6)
