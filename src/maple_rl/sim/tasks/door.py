"""Door: turn the latched handle and pull the door open (robosuite's Door, its reward).

The original's reward and success: docs/original_code.md#environments-and-task-rewards.

The hinge (axis +z) is on the door's robot-side edge and a positive hinge angle swings the free edge
toward the robot (+y), so the door opens by pulling the handle toward the robot along the arc about
the hinge. The latch turns about the door's normal either way (robosuite rewards |angle|) and frees
its tip from the frame past UNLATCHED_ANGLE. Where panel, hinge and lever stand in robosuite 1.5:
docs/tasks.md#door.
"""

from __future__ import annotations

from typing import Any

import numpy as np

from maple_rl.sim.primitives import Workspace
from maple_rl.sim.tasks.base import DEFAULT_THRESHOLDS, PlanStep, Task

UNLATCHED_ANGLE = 1.25  # rad of handle: the latch tip clears the frame (docs/tasks.md#door)
AJAR_ANGLE = 0.05  # rad of hinge past which the latch tip is off the frame (the handle may spring back)
PULL_ANGLE = 0.4  # rad of hinge the scripted plan aims at (the hinge stops at 0.4)
LATCH_STEP = 0.4  # rad of handle arc per reach_osc step of the scripted plan (at most)
MIN_LATCH_STEP = 0.25  # rad (at least: a shorter arc is within reach_osc's 2 cm of the lagging gripper)
LATCH_MARGIN = 0.15  # rad the plan aims beyond UNLATCHED_ANGLE
HINGE_STEP = 0.15  # rad of door arc per reach_osc step (larger pulls slip off the handle)
# The Panda hand is long along its finger axis (world y here) and reaches the door panel when the
# fingers straddle the lever, so the door-side finger barely clears the lever's edge. With the gripper
# held at its reset tilt, aiming 1 cm toward the robot, 1.5 cm toward the lever's tip and 2 cm low
# keeps that finger behind the lever (a finger landing on the lever turns it down and the grasp
# closes on nothing; how often it works: docs/tasks.md#door).
GRASP_OFFSET = np.array([-0.015, 0.01, -0.02])
MAX_PLAN_STEPS = 20

# MAPLE's Door bounds for every primitive, safe height 1.15; the controller clamps every goal,
# atomic ones included, to the same box (MAPLE's train.py, door).
DOOR_BOX = ((-0.25, -0.25, 0.90), (0.05, 0.05, 1.20))
DOOR_WORKSPACE = Workspace(low=DOOR_BOX[0], high=DOOR_BOX[1], lift_height=1.15, position_limits=DOOR_BOX)


class Door(Task):
    """The latched door must be opened past 0.3 rad of hinge."""

    name = "door"
    robosuite_env = "Door"
    robosuite_kwargs = {"use_latch": True}
    primitives = ("atomic", "reach_osc", "grasp", "push", "release")
    workspace = DOOR_WORKSPACE
    thresholds = {**DEFAULT_THRESHOLDS, "grasp": (0.06, 0.06, 0.06)}
    controls_yaw = False  # MAPLE drives Door with OSC_POSITION
    # robosuite's reward, which MAPLE used unchanged: 1 open, else reach <= 0.25 + rotate <= 0.25.
    multipliers = {
        "maple": {"reach": 0.25, "rotate": 0.25, "open": 1.0},
        "robosuite": {"reach": 0.25, "rotate": 0.25, "open": 1.0},
        "uniform": {"reach": 1.0, "rotate": 1.0, "open": 1.0},
    }
    plan = ("grasp", "reach_osc", "reach_osc")

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at the handle; reach_osc is afforded everywhere, pushing nowhere."""
        return {"grasp": [self._handle(env)], "push": []}

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """reach 1 - tanh(10 d(gripper, handle)); rotate |handle angle| / (pi/2), at most 1; open."""
        handle_angle = env.sim.data.qpos[env.handle_qpos_addr]
        return {
            "reach": 1.0 - float(np.tanh(10.0 * np.linalg.norm(env._gripper_to_handle))),
            "rotate": float(min(abs(handle_angle) / (0.5 * np.pi), 1.0)),
            "open": float(self.success(env)),
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """robosuite's: the open bonus on success, else reaching plus turning the handle (normalised)."""
        m = multipliers
        best = max(m["open"], m["reach"] + m["rotate"])
        if stages["open"]:
            return m["open"] / best
        return (m["reach"] * stages["reach"] + m["rotate"] * stages["rotate"]) / best

    def success(self, env: Any) -> bool:
        """robosuite's check: the hinge is open more than 0.3 rad."""
        return bool(env._check_success())

    def stage_success(self, env: Any) -> dict[str, bool]:
        """unlatch: the handle turned far enough to clear the latch; open: success."""
        return {
            "unlatch": bool(abs(env.sim.data.qpos[env.handle_qpos_addr]) >= UNLATCHED_ANGLE),
            "open": self.success(env),
        }

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Grasp the handle, lift it along its arc until the latch clears, pull the door open along
        the hinge's arc (reach_osc moves straight, so each step covers a short piece of arc)."""
        if self.success(env) or step >= MAX_PLAN_STEPS:
            return None
        eef = env.sim.data.site_xpos[env.robots[0].eef_site_id["right"]].copy()
        handle = self._handle(env)
        if np.linalg.norm(eef - handle) > 0.06:
            return PlanStep("grasp", pos=handle + GRASP_OFFSET)
        # Lift the lever: turned down, the wrist runs into the handle's base before the latch clears.
        lifted = -env.sim.data.qpos[env.handle_qpos_addr]
        hinge = env.sim.data.qpos[env.hinge_qpos_addr]
        if lifted < UNLATCHED_ANGLE and hinge < AJAR_ANGLE:
            # At least MIN_LATCH_STEP: a shorter goal is "reached" (2 cm) without turning the lever.
            turn = np.clip(UNLATCHED_ANGLE + LATCH_MARGIN - lifted, MIN_LATCH_STEP, LATCH_STEP)
            return PlanStep("reach_osc", pos=self._rotated(env, eef, env.door.joints[1], -turn))
        turn = min(HINGE_STEP, PULL_ANGLE - hinge)
        return PlanStep("reach_osc", pos=self._rotated(env, eef, env.door.joints[0], turn))

    @staticmethod
    def _handle(env: Any) -> np.ndarray:
        return np.array(env._handle_xpos)

    @staticmethod
    def _rotated(env: Any, point: np.ndarray, joint: str, angle: float) -> np.ndarray:
        """`point` turned by `angle` about a joint's axis (Rodrigues' formula)."""
        joint_id = env.sim.model.joint_name2id(joint)
        anchor, axis = env.sim.data.xanchor[joint_id], env.sim.data.xaxis[joint_id]
        v = point - anchor
        c, s = np.cos(angle), np.sin(angle)
        return anchor + c * v + s * np.cross(axis, v) + (1 - c) * np.dot(axis, v) * axis
