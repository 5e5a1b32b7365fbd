"""MAPLE's Peg Insertion scene: a peg with a green tip and a fixed block with a square through hole.

Dimensions from the original (the robosuite fork's `objects/peg.xml` and
`arenas/table_arena_block.xml`): peg body box half (0.075, 0.02, 0.02) plus a green tip box half
(0.025, 0.02, 0.02) centred 0.10 behind the body's centre, density 100, friction (0.95, 0.3, 0.2),
condim 4, solimp (0.998, 0.998, 0.001). The block (40 cm wide, 16 cm deep, 20 cm high, standing on
the table) has a 6 x 6 cm hole through it along world y, centred 10 cm above the table top (the
fork's 0.125 above the table body's centre); it is built from the fork's four boxes around the hole.
"""

from __future__ import annotations

import numpy as np

from maple_rl.sim.robosuite_setup import import_robosuite
from maple_rl.sim.scenes.tabletop import Placement, TabletopScene, static_box

import_robosuite()
from robosuite.models.objects import CompositeObject  # noqa: E402

PEG_BODY_HALF = (0.075, 0.02, 0.02)
PEG_TIP_HALF = (0.025, 0.02, 0.02)
PEG_TIP_OFFSET = -0.10  # tip centre from the body box's centre, along the peg's x axis
# The peg's root body is its bounding box's centre: x in [-0.125, 0.075] about the body box.
PEG_ROOT_TO_BODY = 0.025
PEG_FRICTION = (0.95, 0.3, 0.2)
PEG_CONDIM = 4
PEG_SOLIMP = (0.998, 0.998, 0.001)
HOLE_OFFSET = (0.0, -0.30, 0.10)  # hole centre, relative to the table top's centre
HOLE_HALF = 0.03  # half of the 6 cm square opening
HOLE_HALF_DEPTH = 0.08  # 16 cm deep
BLOCK_HALF_WIDTH = 0.20  # along world x
BLOCK_HALF_HEIGHT = 0.10
PEG_START = Placement(
    x_range=(-0.08, 0.08),
    y_range=(-0.08, 0.08),
    rotation=(-np.pi / 2 - 3 * np.pi / 8, -np.pi / 2 + 3 * np.pi / 8),
)


class MaplePegInHole(TabletopScene):
    """A peg to be inserted into the block's hole."""

    def free_objects(self) -> list:
        """The peg: body box and green tip, about its bounding box's centre."""
        self.peg = CompositeObject(
            name="peg",
            total_size=(PEG_BODY_HALF[0] + PEG_TIP_HALF[0], PEG_BODY_HALF[1], PEG_BODY_HALF[2]),
            geom_types=("box", "box"),
            geom_sizes=(PEG_BODY_HALF, PEG_TIP_HALF),
            geom_locations=((PEG_ROOT_TO_BODY, 0.0, 0.0), (PEG_ROOT_TO_BODY + PEG_TIP_OFFSET, 0.0, 0.0)),
            geom_names=("body", "tip"),
            geom_rgbas=((0.6, 0.6, 0.6, 1.0), (0.1, 0.7, 0.1, 1.0)),
            geom_frictions=(PEG_FRICTION, PEG_FRICTION),
            geom_condims=(PEG_CONDIM, PEG_CONDIM),
            density=100.0,
            solimp=PEG_SOLIMP,
            locations_relative_to_center=True,
        )
        return [(self.peg, PEG_START)]

    def add_scenery(self, arena) -> None:
        """The block's side boxes, roof and floor around the through hole (its axis along world y)."""
        depth = HOLE_HALF_DEPTH
        side_half_x = (BLOCK_HALF_WIDTH - HOLE_HALF) / 2
        roof_half_z = (BLOCK_HALF_HEIGHT - HOLE_HALF) / 2
        side = (side_half_x, depth, BLOCK_HALF_HEIGHT)
        roof = (HOLE_HALF, depth, roof_half_z)
        boxes = {
            "block_left": ((-HOLE_HALF - side_half_x, 0.0, 0.0), side),
            "block_right": ((HOLE_HALF + side_half_x, 0.0, 0.0), side),
            "block_roof": ((0.0, 0.0, HOLE_HALF + roof_half_z), roof),
            "block_floor": ((0.0, 0.0, -HOLE_HALF - roof_half_z), roof),
        }
        wood = (0.55, 0.4, 0.25, 1.0)
        for name, (offset, half) in boxes.items():
            arena.worldbody.append(static_box(name, self.hole_pos + np.asarray(offset), half, wood))

    def setup_scene_references(self) -> None:
        """The tip geom, for grasp checks."""
        self.peg_tip_geom = next(g for g in self.peg.contact_geoms if g.endswith("tip"))

    @property
    def hole_pos(self) -> np.ndarray:
        """World position of the hole's centre (mid-depth, on its axis)."""
        return self.table_point(HOLE_OFFSET)
