"""NutAssemblyRound: put the round nut onto the round peg.

The original task: docs/original_code.md#environments-and-task-rewards.

robosuite 1.5's env with the pegs of MAPLE's fork (`maple_rl.sim.scenes.nut_scene`), MAPLE's table
offset (-0.075, 0, 0.8), its workspace (the base one) and its lift target.
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from maple_rl.sim.tasks.base import DEFAULT_THRESHOLDS, PlanStep, Task
from maple_rl.sim.tasks.lift import body_yaw, fold_yaw, is_grasped
from maple_rl.sim.tasks.pick_place import staged_placement_reward

LIFT_TARGET = 0.15  # m above the table body's centre, 0.775 (robosuite: 0.20)
REACH_HEIGHT = 0.95  # the reach keypoint's z above the peg, 5 cm above its top (fork: 0.95)
NUT_REST = 0.01  # m: the resting nut's centre above the table
HANDLE_OFFSET = 0.06  # m: the handle's centre from the nut's centre, along the nut's x
ALIGN_TOLERANCE = 0.005  # m: the nut's centre this close to the peg's axis is lowered (1.1 cm clearance)
LOWER_DEPTH = 0.03  # m: the lowering reach aims the nut's centre this far below the peg's top
AROUND_PEG = 0.03  # m: the success check's distance from the peg's axis
# Room for a repeated grasp (one that must turn the hand far runs out of steps while the arm turns:
# docs/tasks.md#nut_assembly) and for the re-aims over the peg, which are one-step reaches.
MAX_PLAN_STEPS = 14


class NutAssemblyRound(Task):
    """The round nut must sit around the round peg, below table + 5 cm, with the gripper away."""

    name = "nut_assembly"
    robosuite_env = "MapleNutAssemblyRound"
    thresholds = {**DEFAULT_THRESHOLDS, "grasp": (0.06, 0.06, 0.06)}
    multipliers = {
        "maple": {"reach": 0.1, "grasp": 0.35, "lift": 0.5, "hover": 0.7, "on_peg": 1.0},
        "robosuite": {"reach": 0.1, "grasp": 0.35, "lift": 0.5, "hover": 0.7, "on_peg": 1.0},
        "uniform": {"reach": 1.0, "grasp": 1.0, "lift": 1.0, "hover": 1.0, "on_peg": 1.0},
    }
    plan = ("grasp", "reach", "release")

    def __init__(self) -> None:
        importlib.import_module("maple_rl.sim.scenes.nut_scene")  # registers MapleNutAssemblyRound

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at the nut's body, reach above the round peg; pushing is never afforded."""
        peg = self._peg(env)
        return {"grasp": [self._nut(env)], "reach": [np.array([peg[0], peg[1], REACH_HEIGHT])], "push": []}

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """reach 1 - tanh(10 d) to the handle; grasp; lift 1 - tanh(15 dz) while held; hover
        1 - tanh(10 d_xy) nut to peg; on_peg (the success check)."""
        nut, peg = self._nut(env), self._peg(env)
        grasped = is_grasped(env, self._nut_object(env))
        handle = env._gripper_to_target(
            gripper=env.robots[0].gripper,
            target=self._nut_object(env).important_sites["handle"],
            target_type="site",
            return_distance=True,
        )
        # The fork measures the lift target from the table body's centre (its top is 2.5 cm higher).
        dz = max(env.sim.data.body_xpos[env.table_body_id][2] + LIFT_TARGET - nut[2], 0.0)
        return {
            "reach": 1.0 - float(np.tanh(10.0 * handle)),
            "grasp": float(grasped),
            "lift": float(grasped) * (1.0 - float(np.tanh(15.0 * dz))),
            "hover": 1.0 - float(np.tanh(10.0 * np.linalg.norm(nut[:2] - peg[:2]))),
            "on_peg": float(self.success(env)),
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """1 on the peg, else the best of reach, grasp, lift and hover (normalised)."""
        return staged_placement_reward(stages, multipliers, "on_peg")

    def success(self, env: Any) -> bool:
        """robosuite's check: the nut is within 3 cm of the peg's axis, low, and the gripper is away."""
        return bool(env._check_success())

    def stage_success(self, env: Any) -> dict[str, bool]:
        """grasp: nut held; lift: held at the lift target; hover: over the peg; on_peg: success."""
        stages = self.stage_rewards(env)
        return {
            "grasp": bool(stages["grasp"]),
            "lift": stages["lift"] > 0.9,
            "hover": stages["hover"] > 0.7,
            "on_peg": bool(stages["on_peg"]),
        }

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Grasp the nut's handle, carry its centre over the peg at the safe height, lower it onto
        the peg's top, release."""
        if self.success(env) or step >= MAX_PLAN_STEPS:
            return None
        nut = self._nut(env)
        if not is_grasped(env, self._nut_object(env)):
            # The handle lies along the nut's x; the fingers close along gripper yaw + pi/2, across it.
            nut_yaw = body_yaw(env, env.obj_body_id[self._nut_object(env).name])
            handle = nut[:2] + HANDLE_OFFSET * np.array([np.cos(nut_yaw), np.sin(nut_yaw)])
            # The nut is spawned above the table and falls during the approach: aim at its resting height.
            return PlanStep(
                "grasp", pos=np.append(handle, env.table_offset[2] + NUT_REST), yaw=fold_yaw(nut_yaw, np.pi)
            )
        peg, top = self._peg(env), self._peg_top(env)
        if nut[2] < top and np.linalg.norm(nut[:2] - peg[:2]) < AROUND_PEG:
            return PlanStep("release")  # below the top and this near the axis, the ring is around the peg
        hand = env.sim.data.site_xpos[env.robots[0].eef_site_id["right"]] - nut  # as the nut hangs now
        if np.linalg.norm(nut[:2] - peg[:2]) > ALIGN_TOLERANCE:
            return PlanStep("reach", pos=np.append(peg[:2] + hand[:2], REACH_HEIGHT))  # at the safe height
        # The reach stops within 2 cm of its goal, so the goal lies LOWER_DEPTH below the top.
        return PlanStep("reach", pos=np.append(peg[:2], top - LOWER_DEPTH) + hand)

    @staticmethod
    def _peg_top(env: Any) -> float:
        """World z of the round peg's top (its body centre plus the cylinder's half-length)."""
        model = env.sim.model._model
        cylinder = next(
            g for g in np.flatnonzero(model.geom_bodyid == env.peg2_body_id) if model.geom_type[g] == 5
        )
        return float(env.sim.data.body_xpos[env.peg2_body_id][2] + model.geom_size[cylinder][1])

    @staticmethod
    def _nut_object(env: Any) -> Any:
        return env.nuts[env.nut_id]

    def _nut(self, env: Any) -> np.ndarray:
        return env.sim.data.body_xpos[env.obj_body_id[self._nut_object(env).name]].copy()

    @staticmethod
    def _peg(env: Any) -> np.ndarray:
        return env.sim.data.body_xpos[env.peg2_body_id].copy()
