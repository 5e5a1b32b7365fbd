"""Task registry: one name per environment, mapped to a factory that builds it; gymnasium ids for each."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym

from maple_rl.errors import UserError
from maple_rl.sim.wrappers import FlatActionWrapper

_FACTORIES: dict[str, Callable[..., gym.Env]] = {}

# gymnasium id -> maple-rl task name, one per built-in robosuite task.
GYM_IDS: dict[str, str] = {
    "maple_rl/Lift-v0": "lift",
    "maple_rl/Stack-v0": "stack",
    "maple_rl/PickPlace-v0": "pick_place",
    "maple_rl/NutAssembly-v0": "nut_assembly",
    "maple_rl/Door-v0": "door",
    "maple_rl/Wipe-v0": "wipe",
    "maple_rl/Cleanup-v0": "cleanup",
    "maple_rl/PegInsertion-v0": "peg_insertion",
    "maple_rl/TripleStack-v0": "stack3",
    "maple_rl/CubeSort-v0": "cube_sort",
}


def register_task(name: str, factory: Callable[..., gym.Env]) -> None:
    """Register `factory(**options) -> gymnasium.Env` under `name`."""
    if name in _FACTORIES:
        raise ValueError(f"task {name!r} is already registered")
    _FACTORIES[name] = factory


def task_names() -> list[str]:
    """Names of all registered tasks, sorted."""
    _load_builtin_tasks()
    return sorted(_FACTORIES)


def make(task: str, flat_action: bool = False, **options: Any) -> gym.Env:
    """Build the primitive environment for `task` (see `task_names()`); `flat_action=True` wraps it in
    `FlatActionWrapper` (MAPLE's single-Box action layout)."""
    _load_builtin_tasks()
    try:
        factory = _FACTORIES[task]
    except KeyError:
        raise UserError(f"unknown task {task!r}; valid tasks: {', '.join(sorted(_FACTORIES))}") from None
    env = factory(**options)
    return FlatActionWrapper(env) if flat_action else env


def register_gym_ids() -> None:
    """Register every id of `GYM_IDS` with gymnasium (idempotent), built by `make`.

    No TimeLimit is added: the env truncates at its own horizon.
    """
    for gym_id, task in GYM_IDS.items():
        if gym_id not in gym.registry:
            gym.register(
                gym_id, entry_point=f"{__name__}:make", kwargs={"task": task}, max_episode_steps=None
            )


def _load_builtin_tasks() -> None:
    # Importing the modules registers their tasks; deferred so `import maple_rl` stays light.
    from maple_rl.sim import tasks, toy  # noqa: F401

    if "toy_point" not in _FACTORIES:
        register_task("toy_point", toy.make_toy_point)
