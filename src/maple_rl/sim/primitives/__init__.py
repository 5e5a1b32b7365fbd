"""Behaviour primitives: one module each, registered here by name.

Adding a primitive: a new module with a `Primitive` subclass, plus one entry in `PRIMITIVES`.
"""

from maple_rl.errors import UserError
from maple_rl.sim.primitives.align import Align
from maple_rl.sim.primitives.atomic import Atomic
from maple_rl.sim.primitives.base import PARAM_DIM, Primitive, RobotState, Workspace
from maple_rl.sim.primitives.grasp import Grasp
from maple_rl.sim.primitives.push import Push
from maple_rl.sim.primitives.reach import Reach
from maple_rl.sim.primitives.reach_osc import ReachOSC
from maple_rl.sim.primitives.release import Release

PRIMITIVES: dict[str, type[Primitive]] = {
    cls.name: cls for cls in (Atomic, Reach, Grasp, Push, Release, Align, ReachOSC)
}
MAPLE_PRIMITIVES = ("atomic", "reach", "grasp", "push", "release")


def primitive_class(name: str) -> type[Primitive]:
    """The primitive class registered as `name`."""
    try:
        return PRIMITIVES[name]
    except KeyError:
        raise UserError(f"unknown primitive {name!r}; valid primitives: {', '.join(PRIMITIVES)}") from None


__all__ = [
    "MAPLE_PRIMITIVES",
    "PARAM_DIM",
    "PRIMITIVES",
    "Primitive",
    "RobotState",
    "Workspace",
    "primitive_class",
]
