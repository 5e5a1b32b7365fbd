"""Tasks that place cubes one after another (Triple Stack, Cube Sort): shared stages and plan.

The cubes are placed in a fixed order. Cube i's stages, each in [0, 1]: reach_i = 1 - tanh(10 d)
(gripper to cube), grasp_i = cube held, lift_i = cube more than 4 cm above its start height,
align_i = lifted and 1 - tanh(10 d_xy(cube, target)), place_i = cube at its target and released.
The reward follows robosuite's Stack, cube by cube: the placed cubes count m_place each, and the
next cube adds max(m_reach reach + m_grasp grasp, lift (m_lift + m_align align)); the sum is
divided by the best possible (every cube placed).
"""

from __future__ import annotations

from typing import Any, ClassVar

import numpy as np

from maple_rl.sim.tasks.base import PlanStep
from maple_rl.sim.tasks.custom_scene import (
    CustomSceneTask,
    closeness,
    gripper_pos,
    holds,
    object_pos,
    object_yaw,
)
from maple_rl.sim.tasks.lift import fold_yaw

LIFT_MARGIN = 0.04  # lifted: more than 4 cm above the resting height
DROP_HEIGHT = 0.015  # the plan releases a cube this far above its resting place
# The plan lets a cube go once it is this close to its release point in x, y (a reach stops within
# 2 cm): the gripper opens over a few control steps, carrying the cube along meanwhile.
RELEASE_TOLERANCE = 0.01
STAGES = ("reach", "grasp", "lift", "align", "place")
SEQUENCE_MULTIPLIERS = {
    # robosuite Stack's levels: reach 0.25 + grasp 0.25, lift 1 + align 0.5, place 2.
    "maple": {"reach": 0.25, "grasp": 0.25, "lift": 1.0, "align": 0.5, "place": 2.0},
    "uniform": {"reach": 1.0, "grasp": 1.0, "lift": 1.0, "align": 1.0, "place": 1.0},
}


class CubeSequenceTask(CustomSceneTask):
    """Place the cubes of `order` one after another, each at its `target`."""

    order: ClassVar[tuple[str, ...]]  # cube names in placing order
    half_sizes: ClassVar[dict[str, float]]  # cube name -> half side
    multipliers = SEQUENCE_MULTIPLIERS

    def target(self, env: Any, index: int) -> np.ndarray:
        """World position where cube `order[index]`'s centre should rest."""
        raise NotImplementedError

    def at_target(self, env: Any, index: int) -> bool:
        """Whether cube `order[index]` rests at its target (not yet checking release)."""
        raise NotImplementedError

    def placed(self, env: Any, index: int) -> bool:
        """Cube `order[index]` rests at its target and the gripper has let it go."""
        return self.at_target(env, index) and not holds(env, self.order[index])

    def placed_count(self, env: Any) -> int:
        """How many cubes, in order, are placed."""
        count = 0
        while count < len(self.order) and self.placed(env, count):
            count += 1
        return count

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at the next cube to place, reach above its target; pushing is not afforded."""
        index = min(self.placed_count(env), len(self.order) - 1)
        return {
            "grasp": [object_pos(env, self.order[index])],
            "reach": [self.release_point(env, index)],
            "push": [],
        }

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """reach/grasp/lift/align/place of every cube, keyed `<stage>_<cube>`."""
        eef = gripper_pos(env)
        stages = {}
        for index, cube in enumerate(self.order):
            pos = object_pos(env, cube)
            lifted = pos[2] > env.table_offset[2] + self.half_sizes[cube] + LIFT_MARGIN
            target = self.target(env, index)
            stages[f"reach_{cube}"] = closeness(float(np.linalg.norm(eef - pos)), 10.0)
            stages[f"grasp_{cube}"] = float(holds(env, cube))
            stages[f"lift_{cube}"] = float(lifted)
            stages[f"align_{cube}"] = float(lifted) * closeness(
                float(np.linalg.norm(pos[:2] - target[:2])), 10.0
            )
            stages[f"place_{cube}"] = float(self.placed(env, index))
        return stages

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """Placed cubes (in order) plus the best partial stage of the next one, over the best."""
        m = multipliers
        total = 0.0
        for cube in self.order:
            if stages[f"place_{cube}"]:
                total += m["place"]
                continue
            total += max(
                m["reach"] * stages[f"reach_{cube}"] + m["grasp"] * stages[f"grasp_{cube}"],
                stages[f"lift_{cube}"] * (m["lift"] + m["align"] * stages[f"align_{cube}"]),
            )
            break
        return total / (m["place"] * len(self.order))

    def success(self, env: Any) -> bool:
        """Every cube is placed."""
        return self.placed_count(env) == len(self.order)

    def release_point(self, env: Any, index: int) -> np.ndarray:
        """Where the gripper lets cube `order[index]` go: just above its target."""
        return self.target(env, index) + np.array([0.0, 0.0, DROP_HEIGHT])

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """The next cube to place: grasp it, reach until it is just above its target, release; a cube
        that was dropped or knocked off is grasped again."""
        if self.success(env) or step >= self.max_plan_steps:
            return None
        index = self.placed_count(env)
        cube = self.order[index]
        if not holds(env, cube):
            # A cube looks the same every quarter turn: take the smallest turn that matches it.
            yaw = fold_yaw(object_yaw(env, cube), np.pi / 2)
            return PlanStep("grasp", pos=object_pos(env, cube), yaw=yaw)
        release = self.release_point(env, index)
        if np.linalg.norm(object_pos(env, cube)[:2] - release[:2]) > RELEASE_TOLERANCE:
            # Aim the gripper so that the cube, wherever it sits between the fingers, is centred.
            held_offset = object_pos(env, cube) - gripper_pos(env)
            held_offset[2] = 0.0
            return PlanStep("reach", pos=release - held_offset)
        return PlanStep("release")

    @property
    def max_plan_steps(self) -> int:
        """Primitives the scripted plan may use: three per cube plus retries."""
        return 4 * len(self.plan)
