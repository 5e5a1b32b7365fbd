"""MAPLE's Pick-and-Place Can scene: robosuite 1.5's PickPlace with the object order of MAPLE's fork.

The fork (`environments/manipulation/pick_place.py`, lines 187-188) numbers the objects can 0,
bread 1, cereal 2, milk 3; robosuite 1.5 numbers them milk 0, bread 1, cereal 2, can 3. An object's
index picks its quadrant of bin 2 (target placement, success check, hover reward, the visual
marker), so in the fork the can belongs in the (-x, -y) quadrant, the one nearest bin 1 and the
robot, and in robosuite 1.5 in the (+x, +y) one.
"""

from __future__ import annotations

from typing import Any

from maple_rl.sim.robosuite_setup import import_robosuite

import_robosuite()
from robosuite.environments.manipulation.pick_place import PickPlace  # noqa: E402
from robosuite.models.objects import (  # noqa: E402
    BreadObject,
    BreadVisualObject,
    CanObject,
    CanVisualObject,
    CerealObject,
    CerealVisualObject,
    MilkObject,
    MilkVisualObject,
)

# The fork's order: (name, object class, visual object class).
FORK_OBJECTS = (
    ("Can", CanObject, CanVisualObject),
    ("Bread", BreadObject, BreadVisualObject),
    ("Cereal", CerealObject, CerealVisualObject),
    ("Milk", MilkObject, MilkVisualObject),
)


class MaplePickPlaceCan(PickPlace):
    """PickPlaceCan (single-object mode 2) with the can as object 0, as in MAPLE's fork."""

    def __init__(self, **kwargs: Any) -> None:
        super().__init__(single_object_mode=2, object_type="can", **kwargs)

    def _load_model(self) -> None:
        # robosuite 1.5's __init__ has set its own order by now; the model is built from this one.
        self.obj_names = [name for name, _, _ in FORK_OBJECTS]
        self.object_to_id = {name.lower(): index for index, name in enumerate(self.obj_names)}
        self.object_id = self.object_to_id["can"]
        super()._load_model()

    def _construct_visual_objects(self) -> None:
        self.visual_objects = [visual(name="Visual" + name) for name, _, visual in FORK_OBJECTS]

    def _construct_objects(self) -> None:
        self.objects = [cls(name=name) for name, cls, _ in FORK_OBJECTS]
