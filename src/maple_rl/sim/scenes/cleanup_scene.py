"""MAPLE's Clean Up scene: a spam box and a jello box on a table with a bin and a grey target area.

Dimensions from the original (the MAPLE robosuite fork's `arenas/table_arena_box.xml`): bin centred
at table-relative (-0.175, -0.175), a floor 0.2 x 0.3 m raised 1.5 cm above the table, 2 cm walls
with tops 7.5 cm above the table (inner 0.18 x 0.28 m); the grey area is centred at table-relative
(-0.15, 0.15). Colours replace the original's box textures.
"""

from __future__ import annotations

import numpy as np

from maple_rl.sim.robosuite_setup import import_robosuite
from maple_rl.sim.scenes.tabletop import Placement, TabletopScene, static_box

import_robosuite()
from robosuite.models.objects import BoxObject  # noqa: E402

BIN_OFFSET = (-0.175, -0.175)  # table-relative bin centre
BIN_INNER_HALF = (0.09, 0.14)  # m, half of 0.18 x 0.28
BIN_WALL_HEIGHT = 0.075  # wall tops above the table top
BIN_WALL_HALF_THICKNESS = 0.01
BIN_FLOOR_HEIGHT = 0.015  # the floor's top above the table top; it spans the walls' outline
PUSH_TARGET_OFFSET = (-0.15, 0.15)  # table-relative centre of the grey area
PUSH_AREA_HALF = 0.10  # the grey square's half side (success radius of the push)
SPAM_HALF_SIZE = (0.03, 0.0165, 0.02475)
JELLO_HALF_SIZE = (0.042, 0.051, 0.015)
START_RANGE = Placement(x_range=(0.0, 0.16), y_range=(-0.16, 0.16))  # random yaw


class MapleCleanup(TabletopScene):
    """Spam goes into the bin, jello is pushed onto the grey area."""

    def free_objects(self) -> list:
        """The spam box and the jello box, both anywhere in the start range at any yaw."""
        self.spam = BoxObject(name="spam", size=SPAM_HALF_SIZE, rgba=(0.15, 0.3, 0.75, 1.0))
        self.jello = BoxObject(name="jello", size=JELLO_HALF_SIZE, rgba=(0.8, 0.15, 0.15, 1.0))
        return [(self.spam, START_RANGE), (self.jello, START_RANGE)]

    def add_scenery(self, arena) -> None:
        """The bin's raised floor and four walls, and the grey push area."""
        centre = self.bin_pos
        wall_z = self.table_offset[2] + BIN_WALL_HEIGHT / 2
        hx, hy = BIN_INNER_HALF
        t = BIN_WALL_HALF_THICKNESS
        brown = (0.45, 0.3, 0.15, 1.0)
        floor = centre + np.array([0.0, 0.0, BIN_FLOOR_HEIGHT / 2])
        arena.worldbody.append(static_box("bin_floor", floor, (hx + t, hy + t, BIN_FLOOR_HEIGHT / 2), brown))
        walls = {  # the fork's layout: the y walls run over the x walls' ends
            "bin_wall_xneg": ((-hx - t, 0.0), (t, hy + t)),
            "bin_wall_xpos": ((hx + t, 0.0), (t, hy + t)),
            "bin_wall_yneg": ((0.0, -hy - t), (hx + 2 * t, t)),
            "bin_wall_ypos": ((0.0, hy + t), (hx + 2 * t, t)),
        }
        for name, ((dx, dy), (sx, sy)) in walls.items():
            pos = np.array([centre[0] + dx, centre[1] + dy, wall_z])
            arena.worldbody.append(static_box(name, pos, (sx, sy, BIN_WALL_HEIGHT / 2), brown))
        area = np.append(self.push_target[:2], self.table_offset[2] + 0.0005)
        grey = (0.5, 0.5, 0.5, 1.0)
        arena.worldbody.append(
            static_box("push_area", area, (PUSH_AREA_HALF, PUSH_AREA_HALF, 0.0005), grey, collide=False)
        )

    @property
    def bin_pos(self) -> np.ndarray:
        """World position of the bin's centre on the table top."""
        return self.table_point((*BIN_OFFSET, 0.0))

    @property
    def push_target(self) -> np.ndarray:
        """World position of the grey area's centre on the table top."""
        return self.table_point((*PUSH_TARGET_OFFSET, 0.0))
