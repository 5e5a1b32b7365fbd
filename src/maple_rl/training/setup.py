"""What a run is built from: its saved config, the torch device, the task's env and a fresh agent."""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

import gymnasium as gym
import torch

from maple_rl.errors import UserError
from maple_rl.learner import HybridSAC
from maple_rl.learner.cpu.allocator import release_free_memory, retain_freed_memory
from maple_rl.sim.registry import TASKS, make
from maple_rl.sim.tasks.base import Task
from maple_rl.training.config import TrainConfig, config_from_file


def resolve_device(device: str) -> str:
    """ "auto" -> "cuda" when a GPU is visible, else "cpu"; "cuda" without a GPU is an error."""
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    if device == "cuda" and not torch.cuda.is_available():
        raise UserError("device 'cuda' requested but torch sees no GPU; use --device cpu or auto")
    return device


def build_env(cfg: TrainConfig, **extra: Any) -> gym.Env:
    """The task's primitive environment with the config's env options (plus e.g. render=True)."""
    env = make(cfg.env.task, **cfg.env.options(), **extra)
    release_free_memory()  # the model compile's peak, otherwise kept as free heap for the whole run
    return env


def build_agent(
    cfg: TrainConfig, obs_dim: int, num_primitives: int, param_dim: int, device: str
) -> HybridSAC:
    """A fresh HybridSAC of these sizes; on the CPU, glibc malloc first keeps freed memory for its updates.

    sac.task_entropy_final None (the maple preset) takes the task's own scale. The thread count is
    the caller's (the trainer sets cfg.torch_threads).
    """
    task_entropy = cfg.sac.task_entropy_final
    if task_entropy is None:
        task_entropy = (
            TASKS[cfg.env.task].task_entropy_final if cfg.env.task in TASKS else Task.task_entropy_final
        )
    if torch.device(device).type == "cpu":
        retain_freed_memory()
    sac = dataclasses.replace(cfg.sac, task_entropy_final=task_entropy)
    return HybridSAC(obs_dim, num_primitives, param_dim, config=sac, device=device)


def read_run_config(run_dir: Path) -> TrainConfig:
    """The TrainConfig saved in RUN/config.json."""
    return config_from_file(Path(run_dir) / "config.json")
