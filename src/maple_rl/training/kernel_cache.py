"""Fill the numba kernel cache in a child process, so that a training process only loads kernels.

A process that compiles the numba kernels itself (the fast path's control loop, robosuite's
transform utilities, the learner's ReLU and policy-objective passes) keeps LLVM's compile memory
for the rest of its life: about 140 MB on a Stack run (docs/performance.md#memory). So the first
run after an install, or after a change of the sources, first runs one tiny epoch of its own
configuration in a child process, which compiles the kernels into the cache; a stamp in the cache
folder marks the device and arithmetic as done.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
import subprocess
import sys
import tempfile
from importlib import metadata
from pathlib import Path

import torch

from maple_rl.learner.precision import use_bf16
from maple_rl.sim.robosuite_setup import numba_cache_dir
from maple_rl.training.config import TrainConfig
from maple_rl.training.setup import resolve_device

# Set in the child, whose own train() must not start another child.
CHILD_FLAG = "MAPLE_RL_KERNEL_CACHE_CHILD"
TINY_BUDGET = 40  # warm-up, exploration and evaluation budget of the child's epoch, and its horizon


def tiny_config(cfg: TrainConfig) -> TrainConfig:
    """One epoch of cfg's task, prior, precision and device, with budgets of one short episode."""
    return dataclasses.replace(
        cfg,
        env=dataclasses.replace(cfg.env, horizon=TINY_BUDGET, horizon_unit=cfg.budget_unit),
        sac=dataclasses.replace(cfg.sac, batch_size=32),
        epochs=1,
        warmup_steps=TINY_BUDGET,
        expl_steps_per_epoch=TINY_BUDGET,
        updates_per_epoch=2,
        eval_every=1,
        eval_steps=TINY_BUDGET,
        replay_size=1_000,
        checkpoint_every=1,
        stop_success=0.0,
    )


def stamp_path(cfg: TrainConfig) -> Path:
    """The stamp of cfg's kernels: the versions, the sources' sizes and times, the device and the arithmetic.

    Not the task: every task runs the same kernels (a task's own use of robosuite's utilities, if
    any is left, compiles in the run).
    """
    package = Path(__file__).resolve().parents[1]  # the maple_rl package
    sources = sorted(package.rglob("*.py"))
    parts = [
        sys.version,
        *(f"{name} {metadata.version(name)}" for name in ("numba", "robosuite", "torch")),
        *(f"{path.relative_to(package)} {path.stat().st_size} {path.stat().st_mtime_ns}" for path in sources),
        device := resolve_device(cfg.device),
        "bf16" if use_bf16(cfg.sac.precision, torch.device(device)) else "fp32",
    ]
    key = hashlib.sha256("\n".join(parts).encode()).hexdigest()[:20]
    return numba_cache_dir() / f"warm_{key}"


def fill_kernel_cache(cfg: TrainConfig) -> bool:
    """Compile cfg's kernels into the cache in a child process unless its stamp exists; True if it ran."""
    if os.environ.get(CHILD_FLAG):
        return False
    stamp = stamp_path(cfg)
    if stamp.exists():
        return False
    with tempfile.TemporaryDirectory() as tmp:
        config = Path(tmp) / "config.json"
        config.write_text(json.dumps(dataclasses.asdict(tiny_config(cfg))))
        child = subprocess.run(
            [
                sys.executable,
                "-m",
                "maple_rl.training.kernel_cache_child",
                str(config),
                str(Path(tmp) / "run"),
            ],
            env={**os.environ, CHILD_FLAG: "1"},
            stdout=subprocess.DEVNULL,
            stderr=subprocess.DEVNULL,
        )
    if child.returncode != 0:  # the run itself then compiles what it needs, and reports any real error
        return False
    stamp.parent.mkdir(parents=True, exist_ok=True)
    stamp.touch()
    return True
