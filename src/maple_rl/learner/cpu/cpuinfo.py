"""What the CPU is: its model, its fastest instruction set, whether it has bf16 matrix units."""

from __future__ import annotations

import functools
import os
import platform

# CPU flags of bf16 matrix units (AMX on Sapphire Rapids and later, AVX512-BF16 on Cooper Lake and AMD Zen 4
# and later).
BF16_CPU_FLAGS = ("amx_bf16", "avx512_bf16")
# The instruction sets reported with every measurement, fastest first (the first one the CPU has).
ISA_FLAGS = ("amx_bf16", "avx512_bf16", "avx512f", "avx2")
# "0" hides the CPU's bf16 units from the learner (tests of the fp32-only paths on any CPU).
BF16_OVERRIDE = "MAPLE_RL_CPU_BF16"


@functools.cache
def _cpuinfo() -> tuple[str, frozenset[str]]:
    """(model name, flags) from /proc/cpuinfo; empty where it cannot be read."""
    model, flags = "", frozenset()
    try:
        with open("/proc/cpuinfo") as cpuinfo:
            for line in cpuinfo:
                key, _, value = line.partition(":")
                if key.strip() == "model name" and not model:
                    model = value.strip()
                elif key.strip() == "flags" and not flags:
                    flags = frozenset(value.split())
    except OSError:
        pass
    return model or platform.processor() or platform.machine(), flags


def cpu_model() -> str:
    """The CPU's model name (e.g. "AMD EPYC")."""
    return _cpuinfo()[0]


def cpu_isa() -> str:
    """The CPU's fastest instruction set of ISA_FLAGS (e.g. "amx_bf16", "avx2"), or "other"."""
    flags = _cpuinfo()[1]
    return next((flag for flag in ISA_FLAGS if flag in flags), "other")


def cpu_has_bf16() -> bool:
    """Whether the CPU has a bf16 matrix instruction set (MAPLE_RL_CPU_BF16=0 says it has none)."""
    if os.environ.get(BF16_OVERRIDE) == "0":
        return False
    return any(flag in _cpuinfo()[1] for flag in BF16_CPU_FLAGS)


def cpu_info() -> dict[str, object]:
    """Where a measurement ran: the CPU's model, its fastest instruction set, whether it has bf16 units."""
    return {"cpu_model": cpu_model(), "cpu_isa": cpu_isa(), "cpu_bf16": cpu_has_bf16()}
