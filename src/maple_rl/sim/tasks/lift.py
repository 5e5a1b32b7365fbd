"""Lift: pick the cube up (robosuite's Lift with MAPLE's staged reward).

The original task: docs/original_code.md#environments-and-task-rewards.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from maple_rl.sim.tasks.base import PlanStep, Task

LIFT_MARGIN = 0.04  # success: cube more than 4 cm above the table top
REACH_OFFSET = np.array([0.0, 0.0, 0.10])  # reach keypoint: 10 cm above the table centre
MAPLE_TABLES = "maple_rl.sim.scenes.maple_tables"  # registers MapleLift and MapleStack with robosuite


def cube_distance(env: Any, body: str) -> float:
    """Distance from the gripper's grip site to a body."""
    return float(
        env._gripper_to_target(env.robots[0].gripper, body, target_type="body", return_distance=True)
    )


def is_grasped(env: Any, obj: Any) -> bool:
    """Whether the gripper holds `obj` (both finger pads touch it)."""
    return bool(env._check_grasp(gripper=env.robots[0].gripper, object_geoms=obj))


class Lift(Task):
    """A cube on the table must be lifted above 4 cm."""

    name = "lift"
    robosuite_env = "MapleLift"  # robosuite's Lift with MAPLE's table offset (-0.075, 0, 0.8)
    multipliers = {
        "maple": {"reach": 1.0, "grasp": 0.25, "lift": 2.25},
        "robosuite": {"reach": 1.0, "grasp": 0.25, "lift": 2.25},
        "uniform": {"reach": 1.0, "grasp": 1.0, "lift": 1.0},
    }
    plan = ("grasp", "reach")

    def __init__(self) -> None:
        importlib.import_module(MAPLE_TABLES)

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at the cube, reach above the table centre; pushing is never afforded."""
        cube = env.sim.data.body_xpos[env.cube_body_id].copy()
        return {"grasp": [cube], "reach": [np.asarray(env.table_offset) + REACH_OFFSET], "push": []}

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """reach = 1 - tanh(10 d), grasp = holding the cube, lift = success."""
        return {
            "reach": 1.0 - float(np.tanh(10.0 * cube_distance(env, env.cube.root_body))),
            "grasp": float(is_grasped(env, env.cube)),
            "lift": float(self.success(env)),
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """The lift bonus on success, else reaching plus grasping."""
        if stages["lift"]:
            return 1.0
        return (
            multipliers["reach"] * stages["reach"] + multipliers["grasp"] * stages["grasp"]
        ) / multipliers["lift"]

    def success(self, env: Any) -> bool:
        """The cube is more than 4 cm above the table top."""
        return bool(env.sim.data.body_xpos[env.cube_body_id][2] > env.table_offset[2] + LIFT_MARGIN)

    def stage_success(self, env: Any) -> dict[str, bool]:
        """grasp: the cube is held; lift: the task is solved."""
        return {"grasp": is_grasped(env, env.cube), "lift": self.success(env)}

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Grasp the cube at its yaw, then reach 15 cm above where it was."""
        cube = env.sim.data.body_xpos[env.cube_body_id].copy()
        if step == 0:
            # A cube looks the same every quarter turn: take the smallest turn that matches it.
            return PlanStep("grasp", pos=cube, yaw=fold_yaw(body_yaw(env, env.cube_body_id), np.pi / 2))
        if step == 1:
            return PlanStep("reach", pos=cube + np.array([0.0, 0.0, 0.15]))
        return None


def fold_yaw(yaw: float, period: float) -> float:
    """The yaw closest to zero that is equivalent to `yaw` for an object symmetric under `period`."""
    return float((yaw + period / 2) % period - period / 2)


def body_yaw(env: Any, body_id: int) -> float:
    """Yaw of a body about world z, from its rotation matrix."""
    rot = env.sim.data.body_xmat[body_id].reshape(3, 3)
    return float(np.arctan2(rot[1, 0], rot[0, 0]))
