"""The Cube Sort scene (thesis 6.2.3): a grey sorting strip across the table, three cubes on white.

The grey strip lies across the far part of the table (table-relative x in [0.04, 0.16], y in
[-0.18, 0.18]) and is divided into three cells along y; the cubes start on the white part nearer
the robot. Seen from the front camera (which looks at the robot from +x), left is world -y.
"""

from __future__ import annotations

import numpy as np

from maple_rl.sim.robosuite_setup import import_robosuite
from maple_rl.sim.scenes.tabletop import Placement, TabletopScene, static_box

import_robosuite()
from robosuite.models.objects import BoxObject  # noqa: E402

# name -> (half side, colour), smallest first: the left-to-right order on the grey strip.
CUBES = {
    "cube_small": (0.018, (0.8, 0.15, 0.15, 1.0)),
    "cube_medium": (0.022, (0.15, 0.3, 0.8, 1.0)),
    "cube_large": (0.026, (0.15, 0.55, 0.15, 1.0)),
}
GREY_CENTRE = (0.10, 0.0)  # table-relative
GREY_HALF = (0.06, 0.18)
CELL_WIDTH = 2 * GREY_HALF[1] / 3  # each cube's cell along y
START_RANGE = Placement(x_range=(-0.09, 0.0), y_range=(-0.14, 0.14))  # white part, random yaw


class MapleCubeSort(TabletopScene):
    """Three cubes to be sorted by size onto the grey strip, smallest on the left."""

    grey_half = GREY_HALF
    cell_width = CELL_WIDTH

    def free_objects(self) -> list:
        """The three cubes, anywhere on the white start area at any yaw."""
        return [
            (BoxObject(name=name, size=(half, half, half), rgba=rgba), START_RANGE)
            for name, (half, rgba) in CUBES.items()
        ]

    def add_scenery(self, arena) -> None:
        """The grey strip, drawn on the table top (visual only)."""
        centre = np.append(self.grey_centre[:2], self.table_offset[2] + 0.0005)
        arena.worldbody.append(
            static_box("sort_area", centre, (*GREY_HALF, 0.0005), (0.5, 0.5, 0.5, 1.0), collide=False)
        )

    @property
    def grey_centre(self) -> np.ndarray:
        """World position of the grey strip's centre on the table top."""
        return self.table_point((*GREY_CENTRE, 0.0))

    def cell_centre(self, slot: int) -> np.ndarray:
        """World position of cell `slot` (0 left, 1 middle, 2 right) on the table top."""
        return self.grey_centre + np.array([0.0, (slot - 1) * CELL_WIDTH, 0.0])
