"""Cube Sort (new in the thesis, 6.2.3): three cubes by size onto the grey strip, smallest left.

Scene (`scenes/cube_sort_scene.py`): a grey strip across the far part of the table, cut into three
cells along y; the cubes (half sides small 0.018, medium 0.022, large 0.026) start on the white
part at any yaw. "Left" is as seen in the front camera, which looks at the robot: world -y.
Observation (object state, 30): per cube (small, medium, large) position, quaternion (xyzw),
position relative to the gripper. The rewards guide the cubes into their cells, largest first
(right cell), then medium (middle), then small (left). Success (the thesis's condition): all
three rest on the grey strip, released, with y(small) < y(medium) < y(large).
Staged success: stage_1 = the largest cube in its (right) cell, released; stage_2 = success.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maple_rl.sim.tasks.cube_sequence import CubeSequenceTask
from maple_rl.sim.tasks.custom_scene import holds, object_pos

HALF_SIZES = {"cube_small": 0.018, "cube_medium": 0.022, "cube_large": 0.026}
CELL = {"cube_small": 0, "cube_medium": 1, "cube_large": 2}  # left, middle, right
RESTING_TOLERANCE = 0.01  # resting on the table: centre within 1 cm of its half side


class CubeSort(CubeSequenceTask):
    """Sort the cubes by size onto the grey strip, smallest on the left."""

    name = "cube_sort"
    robosuite_env = "MapleCubeSort"
    scene_module = "maple_rl.sim.scenes.cube_sort_scene"
    observed = ("cube_small", "cube_medium", "cube_large")
    order = ("cube_large", "cube_medium", "cube_small")
    half_sizes = HALF_SIZES
    plan = ("grasp", "reach", "release") * 3

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """As for every cube sequence, but a push at the next cube is afforded too."""
        points = super().keypoints(env)
        points["push"] = list(points["grasp"])
        return points

    def target(self, env: Any, index: int) -> np.ndarray:
        """The centre of the cube's cell, at resting height."""
        cube = self.order[index]
        return env.cell_centre(CELL[cube]) + np.array([0.0, 0.0, HALF_SIZES[cube]])

    def at_target(self, env: Any, index: int) -> bool:
        """Resting on the table inside its cell."""
        cube = self.order[index]
        offset = np.abs(object_pos(env, cube)[:2] - env.cell_centre(CELL[cube])[:2])
        return on_table(env, cube) and bool(offset[0] <= env.grey_half[0] and offset[1] <= env.cell_width / 2)

    def success(self, env: Any) -> bool:
        """All three rest on the grey strip, released, ordered by size from left (-y) to right."""
        grey = env.grey_centre[:2]
        for cube in self.observed:
            offset = np.abs(object_pos(env, cube)[:2] - grey)
            if not (on_table(env, cube) and np.all(offset <= env.grey_half)) or holds(env, cube):
                return False
        ys = [object_pos(env, cube)[1] for cube in self.observed]
        return bool(ys[0] < ys[1] < ys[2])

    def stage_success(self, env: Any) -> dict[str, bool]:
        """stage_1: the largest cube in its place; stage_2: success."""
        return {"stage_1": self.placed(env, 0), "stage_2": self.success(env)}


def on_table(env: Any, cube: str) -> bool:
    """The cube rests on the table top (not lifted, not on another cube)."""
    height = object_pos(env, cube)[2] - env.table_offset[2]
    return bool(abs(height - HALF_SIZES[cube]) < RESTING_TOLERANCE)
