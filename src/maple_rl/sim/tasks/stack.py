"""Stack: put cube A on cube B (robosuite's Stack with MAPLE's staged reward).

The original task: docs/original_code.md#environments-and-task-rewards.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from maple_rl.sim.tasks.base import PlanStep, Task
from maple_rl.sim.tasks.lift import LIFT_MARGIN, MAPLE_TABLES, body_yaw, cube_distance, fold_yaw, is_grasped

DROP_HEIGHT = 0.055  # m: cube A's centre above cube B's centre when the gripper lets go (rest: 0.045)
DROP_TOLERANCE = 0.02  # m: cube A this close to its drop point is released
MAX_PLAN_STEPS = 8  # primitives the scripted plan may use (retries included)


class Stack(Task):
    """Cube A (half-size 2 cm) must rest on cube B (2.5 cm), released by the gripper."""

    name = "stack"
    robosuite_env = "MapleStack"  # robosuite's Stack with MAPLE's table offset (-0.075, 0, 0.8)
    # reach/grasp form the reaching stage, lift/align the lifting stage, contact/release the stacking
    # stage; MAPLE pays 2.5 for A touching B and 2.0 more once A is released (robosuite: 2.0, released).
    multipliers = {
        "maple": {"reach": 0.25, "grasp": 0.25, "lift": 1.0, "align": 0.5, "contact": 2.5, "release": 2.0},
        "robosuite": {
            "reach": 0.25,
            "grasp": 0.25,
            "lift": 1.0,
            "align": 0.5,
            "contact": 0.0,
            "release": 2.0,
        },
        "uniform": {"reach": 1.0, "grasp": 1.0, "lift": 1.0, "align": 1.0, "contact": 1.0, "release": 1.0},
    }
    # MAPLE's fork scales its best (4.5) by reward_scale / 3, robosuite 1.1's best before the fork raised
    # the release bonus from 0.5 to 2.0: a stacked cube pays 7.5 at reward scale 5.
    reward_maxima = {"maple": 1.5}
    plan = ("grasp", "reach", "release")

    def __init__(self) -> None:
        importlib.import_module(MAPLE_TABLES)

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at cube A, reach at cube B; pushing is never afforded."""
        return {
            "grasp": [self._pos(env, env.cubeA_body_id)],
            "reach": [self._pos(env, env.cubeB_body_id)],
            "push": [],
        }

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """reach 1 - tanh(10 d); grasp; lift (A above the table); align 1 - tanh(|A - B|_xy) when lifted;
        contact (lifted A touches B); release (contact and not held)."""
        cube_a, cube_b = self._pos(env, env.cubeA_body_id), self._pos(env, env.cubeB_body_id)
        grasped = is_grasped(env, env.cubeA)
        lifted = bool(cube_a[2] > env.table_offset[2] + LIFT_MARGIN)
        contact = lifted and bool(env.check_contact(env.cubeA, env.cubeB))
        return {
            "reach": 1.0 - float(np.tanh(10.0 * cube_distance(env, env.cubeA.root_body))),
            "grasp": float(grasped),
            "lift": float(lifted),
            "align": float(lifted) * (1.0 - float(np.tanh(np.linalg.norm(cube_a[:2] - cube_b[:2])))),
            "contact": float(contact),
            "release": float(contact and not grasped),
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """The best of the three stage rewards, divided by the best possible one."""
        m = multipliers
        reaching = m["reach"] * stages["reach"] + m["grasp"] * stages["grasp"]
        lifting = stages["lift"] * (m["lift"] + m["align"] * stages["align"])
        stacking = m["contact"] * stages["contact"] + m["release"] * stages["release"]
        best = max(m["reach"] + m["grasp"], m["lift"] + m["align"], m["contact"] + m["release"])
        return max(reaching, lifting, stacking) / best

    def success(self, env: Any) -> bool:
        """Cube A is lifted, touches cube B and is not held (MAPLE: r_stack > 2.5)."""
        return bool(self.stage_rewards(env)["release"])

    def stage_success(self, env: Any) -> dict[str, bool]:
        """grasp: A held; lift: A above the table; stack: A released on B."""
        stages = self.stage_rewards(env)
        return {
            "grasp": bool(stages["grasp"]),
            "lift": bool(stages["lift"]),
            "stack": bool(stages["release"]),
        }

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Grasp cube A at its yaw, reach just above cube B, release; grasp again after a miss."""
        if self.success(env) or step >= MAX_PLAN_STEPS:
            return None
        cube_a, cube_b = self._pos(env, env.cubeA_body_id), self._pos(env, env.cubeB_body_id)
        if not is_grasped(env, env.cubeA):
            return PlanStep("grasp", pos=cube_a, yaw=fold_yaw(body_yaw(env, env.cubeA_body_id), np.pi / 2))
        above_b = cube_b + np.array([0.0, 0.0, DROP_HEIGHT])
        if np.linalg.norm(cube_a - above_b) > DROP_TOLERANCE:
            return PlanStep(
                "reach", pos=above_b + (env.sim.data.site_xpos[env.robots[0].eef_site_id["right"]] - cube_a)
            )
        return PlanStep("release")

    @staticmethod
    def _pos(env: Any, body_id: int) -> np.ndarray:
        return env.sim.data.body_xpos[body_id].copy()
