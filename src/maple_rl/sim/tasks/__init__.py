"""The task suite: each task registered by name with `maple_rl.make`.

Adding a task: a new module with a `Task` subclass, plus one entry in `TASKS`.
"""

from __future__ import annotations

from typing import Any

from maple_rl.errors import UserError
from maple_rl.sim.registry import register_task
from maple_rl.sim.tasks.base import PlanStep, Task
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


def task_class(name: str) -> type[Task]:
    """The task class registered as `name`."""
    try:
        return TASKS[name]
    except KeyError:
        raise UserError(f"unknown task {name!r}; valid tasks: {', '.join(sorted(TASKS))}") from None


def reference_sequence(name: str) -> list[str]:
    """Primitive names of the task's scripted plan (the human-style reference sequence)."""
    return list(task_class(name).plan)


def _factory(cls: type[Task]) -> Any:
    def make(**options: Any) -> Any:
        from maple_rl.sim.env import PrimitiveEnv

        return PrimitiveEnv(cls(), **options)

    return make


for _name, _cls in TASKS.items():
    register_task(_name, _factory(_cls))

__all__ = ["PlanStep", "TASKS", "Task", "reference_sequence", "task_class"]
