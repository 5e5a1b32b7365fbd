"""Peg Insertion (MAPLE): grasp the peg by its green tip, insert it into the hole.

The original task: docs/original_code.md#environments-and-task-rewards.

Geometry (world frame): the peg's axis a is its x axis, from the tip towards the front end; its
centre c is the body box's centre. The hole's centre H is mid-depth on its axis, which runs along
world y and opens towards +y. t = (c - H) . (0, 1, 0) is the peg centre's offset along the hole
axis (0: centred in the hole; the hole is 16 cm deep, the body 15 cm long), d = the distance of c
from the hole axis, cos = a . (0, -1, 0) (1: pointing straight into the hole).
Observation (object state, 16): peg position (3) and quaternion (xyzw, 4), tip minus gripper
position (3), hole position (3), cos, t, d.
Stage rewards: reach = 1 - tanh(10 d(gripper, tip)); grasp = tip held; align = tip held and the
original's coupled score (the robosuite fork's `peg_in_hole.py`): c = 1 - tanh(1.5 (1 - cos)),
dd = (1 - tanh(15 d)) c, tt = (1 - tanh(7.5 |t|)) c dd, align = (c + dd + 5 tt) / 7, so the depth
term pays only on the hole's axis, pointing into it; insert = success.
Success: d < 0.05, |t| <= 0.05, cos > 0.95.
"""

from __future__ import annotations

import dataclasses
from typing import Any

import numpy as np

from maple_rl.sim.primitives.atomic import POS_SCALE, YAW_SCALE
from maple_rl.sim.tasks.base import DEFAULT_THRESHOLDS, DEFAULT_WORKSPACE, PlanStep
from maple_rl.sim.tasks.custom_scene import (
    CustomSceneTask,
    closeness,
    gripper_pos,
    gripper_yaw,
    holds,
    object_pos,
    object_yaw,
)
from maple_rl.sim.tasks.lift import fold_yaw

HOLE_OUT = np.array([0.0, 1.0, 0.0])  # the hole's axis, pointing out of the opening
ROOT_TO_CENTRE = 0.025  # peg root body (bounding-box centre) to the body box's centre, along a
ROOT_TO_TIP = -0.075
# The original's reach keypoint (docs/original_code.md#environments-and-task-rewards).
REACH_OFFSET = np.array([0.0, 0.30, 0.0])  # reach keypoint in front of the hole
SUCCESS_D, SUCCESS_T, SUCCESS_COS = 0.05, 0.05, 0.95
ALIGN_WEIGHTS = {"cos": 1.0, "d": 1.0, "t": 5.0}
ALIGN_SCALES = {"cos": 1.5, "d": 15.0, "t": 7.5}  # tanh scales (the fork's 3.0 on (1 - cos) / 2 for cos)
# The plan: turn the peg at a safe distance, line it up with its front 4 cm before the opening
# (centre 0.195 m out of the hole's centre), then insert it with atomic steps until its centre is
# 1 cm short of the hole's.
TURN_STANDOFF = 0.30
ENTRY_STANDOFF = 0.195
INSERTED_T = 0.01
SAFE_Z = 0.95
MAX_ATOMIC_STEPS = 8
YAW_MARGIN = 0.02  # keep goals just inside the +-pi/2 yaw range (the ends fold onto each other)

# MAPLE's base bounds, grasp and push z in [0.80, 0.85] (below the hole's axis, z 0.90); the
# controller's z limit is the original's 1.00 (MAPLE's train.py, peg_ins).
PEG_WORKSPACE = dataclasses.replace(
    DEFAULT_WORKSPACE, position_limits=((-0.30, -0.30, 0.75), (0.15, 0.30, 1.00))
)
PUSH_TOP = PEG_WORKSPACE.bounds("push")[1][2]


class PegInsertion(CustomSceneTask):
    """Grasp the peg at its tip and insert it into the block's hole."""

    name = "peg_insertion"
    robosuite_env = "MaplePegInHole"
    scene_module = "maple_rl.sim.scenes.peg_scene"
    observed = ("peg",)
    workspace = PEG_WORKSPACE
    thresholds = {**DEFAULT_THRESHOLDS, "reach": (0.06, 0.06, 0.06)}
    multipliers = {
        "maple": {"reach": 0.1, "grasp": 0.15, "align": 0.85, "insert": 1.0},
        "uniform": {"reach": 1.0, "grasp": 1.0, "align": 1.0, "insert": 1.0},
    }
    plan = ("grasp", "reach", "push", "atomic")
    task_entropy_final = 0.375  # MAPLE's train.py, peg_ins: one_hot_factor 0.375

    def object_state(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Peg position and quaternion, tip relative to the gripper, hole position, cos, t, d."""
        body = env.object_body_ids["peg"]
        cos, t, d = self.insertion(env)
        return np.concatenate(
            [
                np.array(env.sim.data.body_xpos[body]),
                np.roll(np.array(env.sim.data.body_xquat[body]), -1),
                self.tip_pos(env) - gripper_pos(env),
                env.hole_pos,
                [cos, t, d],
            ]
        )

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at the tip; reach and align 30 cm in front of the hole; pushing is not afforded."""
        front = env.hole_pos + REACH_OFFSET
        return {"grasp": [self.tip_pos(env)], "reach": [front], "align": [front], "push": []}

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """reach the tip, grasp it, align the peg with the hole, insert it."""
        cos, t, d = self.insertion(env)
        held = holds(env, "peg", geoms=[env.peg_tip_geom])
        return {
            "reach": closeness(float(np.linalg.norm(gripper_pos(env) - self.tip_pos(env))), 10.0),
            "grasp": float(held),
            "align": float(held) * align_score(cos, t, d),
            "insert": float(self.success(env)),
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """max(reach, grasp, align between the grasp and align levels, insert), over insert."""
        m = multipliers
        level = max(
            m["reach"] * stages["reach"],
            m["grasp"] * stages["grasp"],
            stages["grasp"] * (m["grasp"] + (m["align"] - m["grasp"]) * stages["align"]),
            m["insert"] * stages["insert"],
        )
        return level / m["insert"]

    def success(self, env: Any) -> bool:
        """d < 0.05, |t| <= 0.05 and cos > 0.95."""
        cos, t, d = self.insertion(env)
        return bool(d < SUCCESS_D and abs(t) <= SUCCESS_T and cos > SUCCESS_COS)

    def stage_success(self, env: Any) -> dict[str, bool]:
        """grasp: the tip is held; success: the peg is inserted."""
        return {"grasp": holds(env, "peg", geoms=[env.peg_tip_geom]), "success": self.success(env)}

    # -- geometry ------------------------------------------------------------------------------
    def axis(self, env: Any) -> np.ndarray:
        """The peg's axis a (world), from the tip towards the front."""
        return np.array(env.sim.data.body_xmat[env.object_body_ids["peg"]]).reshape(3, 3)[:, 0]

    def centre(self, env: Any) -> np.ndarray:
        """The body box's centre c."""
        return object_pos(env, "peg") + ROOT_TO_CENTRE * self.axis(env)

    def tip_pos(self, env: Any) -> np.ndarray:
        """The green tip's centre."""
        return object_pos(env, "peg") + ROOT_TO_TIP * self.axis(env)

    def insertion(self, env: Any) -> tuple[float, float, float]:
        """(cos, t, d) of the peg against the hole, as defined in the module docstring."""
        offset = self.centre(env) - env.hole_pos
        t = float(offset @ HOLE_OUT)
        d = float(np.linalg.norm(offset - t * HOLE_OUT))
        cos = float(self.axis(env) @ -HOLE_OUT)
        return cos, t, d

    # -- scripted plan -------------------------------------------------------------------------
    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Grasp the tip, reach up in front of the hole, line the peg up with a push, insert it with
        atomic steps.

        The push's approach turns the peg at the safe height and lowers it in front of the hole to
        the push's highest start (z 0.85); its displacement lifts it onto the hole's axis. Atomic
        steps then move it in (the push's bounds cannot start at the hole's height, as in the
        original). The plan uses no `align`, so it runs with and without it in the set.
        """
        if step == 0:
            yaw = fold_yaw(object_yaw(env, "peg"), np.pi)  # fingers across the peg
            return PlanStep("grasp", pos=self.tip_pos(env), yaw=yaw)
        if step == 1:
            return PlanStep("reach", pos=np.append(env.hole_pos[:2] + [0.0, TURN_STANDOFF], SAFE_Z))
        if step == 2:
            yaw, entry = self.entry_pose(env, ENTRY_STANDOFF)
            start = np.append(entry[:2], min(entry[2], PUSH_TOP))
            return PlanStep("push", pos=start, yaw=yaw, delta=entry - start)
        if step < 3 + MAX_ATOMIC_STEPS and not self.success(env):
            yaw, inserted = self.entry_pose(env, INSERTED_T)
            move = np.clip((inserted - gripper_pos(env)) / POS_SCALE, -1.0, 1.0)
            turn = np.clip(wrap(yaw - gripper_yaw(env)) / YAW_SCALE, -1.0, 1.0)
            return PlanStep("atomic", delta=np.append(move, turn), gripper=1.0)
        return None

    def entry_pose(self, env: Any, standoff: float) -> tuple[float, np.ndarray]:
        """Gripper yaw and position that put the peg on the hole's axis, its centre `standoff` out.

        Uses the grasp as it is: the peg's pose relative to the gripper is kept, turned to point
        the peg into the hole.
        """
        gripper = gripper_pos(env)
        current_yaw = gripper_yaw(env)
        peg_yaw = object_yaw(env, "peg")
        turn = wrap(-np.pi / 2 - peg_yaw)
        yaw = float(np.clip(wrap(current_yaw + turn), -np.pi / 2 + YAW_MARGIN, np.pi / 2 - YAW_MARGIN))
        turn = yaw - current_yaw
        c, s = np.cos(turn), np.sin(turn)
        rotation = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        grip_from_centre = rotation @ (gripper - self.centre(env))
        centre = env.hole_pos + standoff * HOLE_OUT
        return yaw, centre + grip_from_centre


def align_score(cos: float, t: float, d: float) -> float:
    """The original's coupled alignment score in [0, 1]: distance and depth pay only when aligned."""
    cos_term = closeness(1.0 - cos, ALIGN_SCALES["cos"])
    d_term = closeness(d, ALIGN_SCALES["d"]) * cos_term
    t_term = closeness(abs(t), ALIGN_SCALES["t"]) * cos_term * d_term
    w = ALIGN_WEIGHTS
    return (w["cos"] * cos_term + w["d"] * d_term + w["t"] * t_term) / sum(w.values())


def wrap(angle: float) -> float:
    """An angle wrapped into (-pi, pi]."""
    return float((angle + np.pi) % (2 * np.pi) - np.pi)
