"""Which arithmetic the learner uses: bf16 compute where the hardware runs it fast, else fp32."""

from __future__ import annotations

import torch

from maple_rl.errors import UserError
from maple_rl.learner.cpu.cpuinfo import cpu_has_bf16, cpu_isa, cpu_model


def bf16_supported(device: torch.device) -> bool:
    """Whether bf16 matrix arithmetic is fast on this device."""
    if device.type == "cuda":
        return torch.cuda.is_bf16_supported()
    return device.type == "cpu" and cpu_has_bf16()


def use_bf16(precision: str, device: torch.device) -> bool:
    """Resolve a precision setting ("auto", "bf16", "fp32") to whether the networks compute in bf16.

    "bf16" on a device without bf16 units is an error: oneDNN has no bf16 kernels there.
    """
    if precision == "auto":
        return bf16_supported(device)
    if precision == "fp32":
        return False
    if precision == "bf16":
        if not bf16_supported(device):
            where = f"this CPU ({cpu_model()}, {cpu_isa()})" if device.type == "cpu" else str(device)
            raise UserError(
                f"sac.precision 'bf16' needs bf16 hardware (AMX-BF16 or AVX512-BF16 on a CPU, or a GPU "
                f"with bf16), and {where} has none; use 'auto' (fp32 here) or 'fp32'"
            )
        return True
    raise UserError(f"precision must be 'auto', 'bf16' or 'fp32', got {precision!r}")
