"""Hybrid-SAC hyperparameters (MAPLE's defaults) and the entropy-target schedule."""

from __future__ import annotations

import math
from dataclasses import dataclass

from maple_rl.errors import UserError

PRECISIONS = ("auto", "bf16", "fp32")
KERNELS = ("auto", "plain")


@dataclass
class SACConfig:
    """Hyperparameters of the hybrid SAC learner; defaults follow the original MAPLE code."""

    hidden_size: int = 256
    num_layers: int = 2
    lr: float = 3e-5  # Adam, for policy, Q functions and both temperatures
    gamma: float = 0.99  # per primitive step
    tau: float = 1e-3  # Polyak factor, every update
    batch_size: int = 1024
    # Entropy targets: task policy scale * ln K, parameter policy scale * P. As in the original code,
    # whose trainer switches at the end of an epoch, epochs 1 to switch + 1 use the "initial" scales,
    # epoch 0 and later ones the "final" scales; -1 uses the final scales throughout (the thesis
    # preset skips the high-entropy phase). task_entropy_final None: the task's own scale, which
    # the trainer fills in (the maple preset: the original's per-task value).
    entropy_switch_epoch: int = 200
    task_entropy_initial: float = 0.97
    task_entropy_final: float | None = 0.5
    param_entropy_initial: float = 0.0
    param_entropy_final: float = -1.0
    precision: str = "auto"  # "auto" (bf16 where the hardware has it), "bf16" or "fp32"
    # "auto": the CPU machinery of learner/cpu on a CPU, plain torch ops on other devices; "plain":
    # plain torch ops everywhere (learner/kernels.py)
    kernels: str = "auto"
    # torch.compile the network forwards: the same updates, but inductor's kernels replace the fused
    # oneDNN calls, which is slower on a CPU (docs/performance.md#where-an-updates-time-goes)
    compile: bool = False

    def __post_init__(self) -> None:
        if self.precision not in PRECISIONS:
            raise UserError(f"sac.precision must be one of {', '.join(PRECISIONS)}, got {self.precision!r}")
        if self.kernels not in KERNELS:
            raise UserError(f"sac.kernels must be one of {', '.join(KERNELS)}, got {self.kernels!r}")
        for name in ("hidden_size", "num_layers", "batch_size"):
            if getattr(self, name) < 1:
                raise UserError(f"sac.{name} must be a positive integer, got {getattr(self, name)}")
        if not 0.0 < self.tau <= 1.0:
            raise UserError(f"sac.tau must be in (0, 1], got {self.tau}")
        if not 0.0 <= self.gamma <= 1.0:
            raise UserError(f"sac.gamma must be in [0, 1], got {self.gamma}")
        if self.lr <= 0.0:
            raise UserError(f"sac.lr must be positive, got {self.lr}")


def entropy_targets(
    config: SACConfig, num_primitives: int, param_dim: int, epoch: int
) -> tuple[float, float]:
    """(task-policy target, parameter-policy target) for this epoch; K = 1 gives a task target of 0."""
    if config.task_entropy_final is None:
        raise ValueError("sac.task_entropy_final is None: give the task's scale (the trainer fills it in)")
    initial = 0 < epoch <= config.entropy_switch_epoch + 1
    task_scale = config.task_entropy_initial if initial else config.task_entropy_final
    param_scale = config.param_entropy_initial if initial else config.param_entropy_final
    return task_scale * math.log(num_primitives), param_scale * param_dim
