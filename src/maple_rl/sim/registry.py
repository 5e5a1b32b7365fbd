"""Task registry: the table of built-in tasks, one name per environment mapped to a factory that builds it;
gymnasium ids for each.

Adding a task: a new module under `maple_rl.sim.tasks` with a `Task` subclass, plus one entry in `TASKS`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym

from maple_rl.errors import UserError
from maple_rl.sim.tasks.base import Task
from maple_rl.sim.tasks.cleanup import Cleanup
from maple_rl.sim.tasks.cube_sort import CubeSort
from maple_rl.sim.tasks.door import Door
from maple_rl.sim.tasks.lift import Lift
from maple_rl.sim.tasks.nut_assembly import NutAssemblyRound
from maple_rl.sim.tasks.peg_insertion import PegInsertion
from maple_rl.sim.tasks.pick_place import PickPlaceCan
from maple_rl.sim.tasks.stack import Stack
from maple_rl.sim.tasks.stack3 import Stack3
from maple_rl.sim.tasks.wipe import Wipe
from maple_rl.sim.toy import make_toy_point
from maple_rl.sim.wrappers import FlatActionWrapper

# The simulated task suite by name; each is built as a `PrimitiveEnv` around the task.
TASKS: dict[str, type[Task]] = {
    cls.name: cls
    for cls in (
        Lift,
        Stack,
        PickPlaceCan,
        NutAssemblyRound,
        Door,
        Wipe,
        Cleanup,
        Stack3,
        CubeSort,
        PegInsertion,
    )
}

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


def _task_factory(cls: type[Task]) -> Callable[..., gym.Env]:
    def build(**options: Any) -> gym.Env:
        from maple_rl.sim.env import PrimitiveEnv  # deferred: imports mujoco and robosuite

        return PrimitiveEnv(cls(), **options)

    return build


# Every task `make` builds: the suite, the pure-numpy toy task, then those added by `register_task`.
_FACTORIES: dict[str, Callable[..., gym.Env]] = {
    **{name: _task_factory(cls) for name, cls in TASKS.items()},
    "toy_point": make_toy_point,
}


def register_task(name: str, factory: Callable[..., gym.Env]) -> None:
    """Register `factory(**options) -> gymnasium.Env` under `name`."""
    if name in _FACTORIES:
        raise ValueError(f"task {name!r} is already registered")
    _FACTORIES[name] = factory


def task_names() -> list[str]:
    """Names of all registered tasks, sorted."""
    return sorted(_FACTORIES)


def task_class(name: str) -> type[Task]:
    """The task class registered as `name`."""
    try:
        return TASKS[name]
    except KeyError:
        raise UserError(f"unknown task {name!r}; valid tasks: {', '.join(sorted(TASKS))}") from None


def reference_sequence(name: str) -> list[str]:
    """Primitive names of the task's scripted plan (the human-style reference sequence)."""
    return list(task_class(name).plan)


def make(task: str, flat_action: bool = False, **options: Any) -> gym.Env:
    """Build the primitive environment for `task` (see `task_names()`); `flat_action=True` wraps it in
    `FlatActionWrapper` (MAPLE's single-Box action layout)."""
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
