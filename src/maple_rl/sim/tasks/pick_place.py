"""PickPlaceCan: carry the can from bin 1 into its quadrant of bin 2.

The original task: docs/original_code.md#environments-and-task-rewards.

robosuite's PickPlaceCan in single-object mode 2 with MAPLE's object order (the can is object 0,
so its quadrant is bin 2's (-x, -y) one; `maple_rl.sim.scenes.pick_place_scene`), bin positions,
lift target (bin 2 + 0.20 m instead of + 0.25 m) and placement margin (0.095 m instead of 0.05 m).
"""

from __future__ import annotations

import importlib
from typing import Any

import numpy as np

from maple_rl.sim.primitives import Workspace
from maple_rl.sim.tasks.base import DEFAULT_THRESHOLDS, PlanStep, Task
from maple_rl.sim.tasks.lift import cube_distance, is_grasped

BIN1_POS = (0.0, -0.25, 0.80)
BIN2_POS = (0.0, 0.28, 0.80)
LIFT_TARGET = 0.20  # m above bin 2 (robosuite: 0.25)
PLACEMENT_MARGIN = 0.095  # m kept free at the walls of bin 1 when placing the can (robosuite: 0.05)
RELEASE_HEIGHT = 0.15  # m above the target's floor where the scripted plan lets go
MAX_PLAN_STEPS = 8


def staged_placement_reward(stages: dict[str, float], multipliers: dict[str, float], placed: str) -> float:
    """robosuite's pick-and-place scheme: the `placed` bonus, else the best of reach, grasp, lift
    and hover, normalised by the best possible value (shared by PickPlaceCan and NutAssemblyRound)."""
    m = multipliers
    best = max(m[placed], m["hover"])
    if stages[placed]:
        return m[placed] / best
    lifting = stages["grasp"] * (m["grasp"] + stages["lift"] * (m["lift"] - m["grasp"]))
    # Above the target, hovering starts from the full lift reward (robosuite, to encourage dropping).
    base = m["lift"] if stages.get("above", 0.0) else lifting
    hovering = base + stages["hover"] * (m["hover"] - m["lift"])
    return max(m["reach"] * stages["reach"], m["grasp"] * stages["grasp"], lifting, hovering) / best


class PickPlaceCan(Task):
    """Put the can into its bin-2 quadrant (the fork's, nearest bin 1), with the gripper away from it."""

    name = "pick_place"
    robosuite_env = "MaplePickPlaceCan"
    robosuite_kwargs = {"bin1_pos": BIN1_POS, "bin2_pos": BIN2_POS}
    workspace = Workspace(
        low=(-0.15, -0.50, 0.82),
        high=(0.15, 0.50, 1.02),
        lift_height=1.0,
        position_limits=((-0.15, -0.50, 0.75), (0.15, 0.50, 1.15)),
        overrides={
            "grasp": ((-0.15, -0.50, 0.82), (0.15, 0.50, 0.88)),
            "push": ((-0.15, -0.50, 0.82), (0.15, 0.50, 0.88)),
        },
    )
    thresholds = {**DEFAULT_THRESHOLDS, "reach": (0.15, 0.25, 0.06)}
    # robosuite's staged scheme: reach 0.1, grasp 0.35, lift 0.35-0.5, hover 0.5-0.7, in bin 1.
    multipliers = {
        "maple": {"reach": 0.1, "grasp": 0.35, "lift": 0.5, "hover": 0.7, "in_bin": 1.0},
        "robosuite": {"reach": 0.1, "grasp": 0.35, "lift": 0.5, "hover": 0.7, "in_bin": 1.0},
        "uniform": {"reach": 1.0, "grasp": 1.0, "lift": 1.0, "hover": 1.0, "in_bin": 1.0},
    }
    plan = ("grasp", "reach", "release")

    def __init__(self) -> None:
        importlib.import_module("maple_rl.sim.scenes.pick_place_scene")  # registers MaplePickPlaceCan

    def configure_scene(self, env: Any) -> None:
        """Keep the can PLACEMENT_MARGIN away from bin 1's walls, as MAPLE does."""
        sampler = env.placement_initializer.samplers["CollisionObjectSampler"]
        half = np.asarray(env.model.mujoco_arena.table_full_size[:2]) / 2 - PLACEMENT_MARGIN
        sampler.x_range = [-half[0], half[0]]
        sampler.y_range = [-half[1], half[1]]

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at the can, reach 20 cm above bin 2's centre; pushing is never afforded."""
        return {"grasp": [self._can(env)], "reach": [env.bin2_pos + np.array([0.0, 0.0, 0.20])], "push": []}

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """reach 1 - tanh(10 d); grasp; lift 1 - tanh(15 dz) while held; hover 1 - tanh(10 d_xy)
        to the target; above (within a quarter bin of the target); in_bin (the success check)."""
        can, target = self._can(env), self._target(env)
        grasped = is_grasped(env, env.objects[env.object_id])
        offset = np.abs(can[:2] - target[:2])
        return {
            "reach": 1.0 - float(np.tanh(10.0 * cube_distance(env, env.objects[env.object_id].root_body))),
            "grasp": float(grasped),
            "lift": float(grasped)
            * (1.0 - float(np.tanh(15.0 * max(env.bin2_pos[2] + LIFT_TARGET - can[2], 0.0)))),
            "hover": 1.0 - float(np.tanh(10.0 * np.linalg.norm(can[:2] - target[:2]))),
            "above": float(np.all(offset < np.asarray(env.bin_size[:2]) / 4.0)),
            "in_bin": float(self.success(env)),
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """1 in the bin, else the best of reach, grasp, lift and hover (normalised)."""
        return staged_placement_reward(stages, multipliers, "in_bin")

    def success(self, env: Any) -> bool:
        """robosuite's check: the can is in its quadrant below bin 2 + 0.1 and the gripper is away."""
        return bool(env._check_success())

    def stage_success(self, env: Any) -> dict[str, bool]:
        """grasp: can held; lift: held at the lift target; hover: above its quadrant; place: success."""
        stages = self.stage_rewards(env)
        return {
            "grasp": bool(stages["grasp"]),
            "lift": stages["lift"] > 0.9,
            "hover": bool(stages["above"]),
            "place": bool(stages["in_bin"]),
        }

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Grasp the can, reach over its quadrant of bin 2, release; grasp again after a miss."""
        if self.success(env) or step >= MAX_PLAN_STEPS:
            return None
        can = self._can(env)
        if not is_grasped(env, env.objects[env.object_id]):
            return PlanStep("grasp", pos=can)
        drop = self._target(env) + np.array([0.0, 0.0, RELEASE_HEIGHT])
        if np.linalg.norm(can[:2] - drop[:2]) > 0.02 or can[2] > drop[2] + 0.03:
            eef = env.sim.data.site_xpos[env.robots[0].eef_site_id["right"]]
            return PlanStep("reach", pos=drop + (eef - can))
        return PlanStep("release")

    @staticmethod
    def _can(env: Any) -> np.ndarray:
        return env.sim.data.body_xpos[env.obj_body_id[env.objects[env.object_id].name]].copy()

    @staticmethod
    def _target(env: Any) -> np.ndarray:
        return np.asarray(env.target_bin_placements[env.object_id], dtype=float)
