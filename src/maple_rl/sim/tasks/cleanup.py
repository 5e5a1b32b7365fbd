"""Clean Up (MAPLE): the spam box into the bin, the jello box onto the grey area.

The original task: docs/original_code.md#environments-and-task-rewards.

Observation (object state, 14, the original's layout): the spam's and the jello's positions, then
their quaternions (xyzw). Stage rewards (each in [0, 1]), as the MAPLE robosuite fork's
`cleanup.py`: reach = 1 - tanh(10 d(gripper, spam)); grasp = spam held; lift = held and
1 - tanh(15 (z* - z)) with z* 12.5 cm above the table top; hover = held and 1 - tanh(10 d_xy(spam,
bin)); in_bin = spam in the bin; push = 1 - tanh(5 d_xy(jello, grey centre)).
"""

from __future__ import annotations

from typing import Any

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

# The original's success test (docs/original_code.md#environments-and-task-rewards).
IN_BIN_HALF = (0.10, 0.15)  # |dx|, |dy| from the bin centre
IN_BIN_MAX_HEIGHT = 0.05  # spam centre below table + 5 cm
PUSH_SUCCESS_RADIUS = 0.10
# The fork measures heights from the table body's centre, 2.5 cm below the top: its lift target and
# its reach keypoint, 0.15 above that centre, lie 12.5 cm above the table top.
LIFT_HEIGHT = 0.125  # lift target above the table top
BIN_REACH_OFFSET = np.array([0.0, 0.0, 0.125])  # reach keypoint above the bin's centre on the table top
RELEASE_SHIFT = np.array([0.04, 0.04, 0.0])  # release point off the bin keypoint (afforded), off the base
PUSH_HEIGHT = 0.018  # grip site above the table while pushing: the fingertips reach 1.1 cm lower
PUSH_BACKOFF = 0.09  # push start behind the jello centre: the closed fingers clear its corners (6.6 cm)
PUSH_CONTACT = 0.045  # jello centre ahead of the gripper when pushed (about its half size)
PUSH_REPEAT_DISTANCE = 0.05  # the plan pushes again when the jello stopped farther than this
MAX_PUSHES = 6  # the horizon (150 steps) usually ends the episode first
MAX_PUSH_STEP = 0.24  # m per axis, inside the push primitive's 0.25 m range
FIRST_PUSH_AIM = np.array([0.0, 0.05])  # the first push aims past the grey centre, away from the bin


class Cleanup(CustomSceneTask):
    """Put the spam box into the bin and push the jello box onto the grey area."""

    name = "cleanup"
    robosuite_env = "MapleCleanup"
    scene_module = "maple_rl.sim.scenes.cleanup_scene"
    observed = ("spam", "jello")
    multipliers = {
        # PickPlace's stage levels (reach .1, grasp .35, lift .35-.5, hover .5-.7, in bin 1) plus
        # the push term, which MAPLE adds with weight 1.
        "maple": {"reach": 0.1, "grasp": 0.35, "lift": 0.5, "hover": 0.7, "in_bin": 1.0, "push": 1.0},
        "uniform": {"reach": 1.0, "grasp": 1.0, "lift": 1.0, "hover": 1.0, "in_bin": 1.0, "push": 1.0},
    }
    # The fork adds the pick-and-place and the push rewards (each at most 1) and scales the sum by
    # reward_scale: a solved Clean Up pays 10 at reward scale 5.
    reward_maxima = {"maple": 2.0}
    plan = ("grasp", "reach", "release", "push")

    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Grasp at the spam, reach 12.5 cm above the bin, push at the jello."""
        return {
            "grasp": [object_pos(env, "spam")],
            "reach": [env.bin_pos + BIN_REACH_OFFSET],
            "push": [object_pos(env, "jello")],
        }

    def stage_rewards(self, env: Any) -> dict[str, float]:
        """The pick-and-place stages of the spam, then the push of the jello."""
        spam = object_pos(env, "spam")
        held = float(holds(env, "spam"))
        return {
            "reach": closeness(float(np.linalg.norm(gripper_pos(env) - spam)), 10.0),
            "grasp": held,
            "lift": held * closeness(max(env.table_offset[2] + LIFT_HEIGHT - spam[2], 0.0), 15.0),
            "hover": held * closeness(float(np.linalg.norm(spam[:2] - env.bin_pos[:2])), 10.0),
            "in_bin": float(self.spam_in_bin(env)),
            "push": closeness(self.push_distance(env), 5.0),
        }

    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """(in_bin, else the best partial pick-and-place stage) + push, over its maximum.

        While the spam is held, lift rises from the grasp level to the lift level and hover adds up
        to (hover - lift) on top of it, so hover is never below lift (the fork's max over the stages).
        """
        m = multipliers
        if stages["in_bin"]:
            place = m["in_bin"]
        else:
            lifting = m["grasp"] + (m["lift"] - m["grasp"]) * stages["lift"]
            place = max(
                m["reach"] * stages["reach"],
                stages["grasp"] * (lifting + (m["hover"] - m["lift"]) * stages["hover"]),
            )
        return (place + m["push"] * stages["push"]) / (m["in_bin"] + m["push"])

    def object_state(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
        """Spam and jello positions, then their quaternions (xyzw): the fork's 14 numbers."""
        bodies = [env.object_body_ids[name] for name in self.observed]
        positions = [env.sim.data.body_xpos[body] for body in bodies]
        quats = [np.roll(env.sim.data.body_xquat[body], -1) for body in bodies]
        return np.concatenate(positions + quats)

    def success(self, env: Any) -> bool:
        """Spam in the bin and the jello within 10 cm of the grey area's centre."""
        return self.spam_in_bin(env) and self.push_distance(env) <= PUSH_SUCCESS_RADIUS

    def stage_success(self, env: Any) -> dict[str, bool]:
        """in_bin: the spam is in the bin; pushed: the jello is on the grey area; success: both."""
        return {
            "in_bin": self.spam_in_bin(env),
            "pushed": self.push_distance(env) <= PUSH_SUCCESS_RADIUS,
            "success": self.success(env),
        }

    def spam_in_bin(self, env: Any) -> bool:
        """The spam's centre is inside the bin's footprint and low (not carried above it)."""
        spam = object_pos(env, "spam")
        dx, dy = np.abs(spam[:2] - env.bin_pos[:2])
        return bool(
            dx < IN_BIN_HALF[0] and dy < IN_BIN_HALF[1] and spam[2] < env.table_offset[2] + IN_BIN_MAX_HEIGHT
        )

    def push_distance(self, env: Any) -> float:
        """Horizontal distance of the jello from the grey area's centre."""
        return float(np.linalg.norm(object_pos(env, "jello")[:2] - env.push_target[:2]))

    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Grasp the spam, reach over the bin, release; push the jello, then re-aim and push again.

        The release point lies 4 cm off the bin keypoint towards the table (still afforded): over
        the bin's centre, next to the base, the wrist drifts while the gripper opens.
        The first push aims 5 cm past the grey centre, away from the bin: a push cut short by its
        20 steps then leaves the jello where the next push can start behind it (a start near the
        bin puts the hand on its wall). It approaches the jello itself: its absolute yaw turns the
        wrist back from the spam grasp's yaw on the way (a reach keeps the turned wrist, which then
        runs into joint 6's limit on the way out from the bin). The jello slides sideways off the
        narrow closed fingers, so reach-and-push pairs (the reach, not afforded by MAPLE's keypoints,
        pays the affordance penalty but saves the push's 20 steps for the sweep) re-aim at its new
        position while it is more than 5 cm from the grey area's centre.
        """
        if step == 0:
            yaw = fold_yaw(object_yaw(env, "spam"), np.pi)  # fingers across the spam's thin side
            return PlanStep("grasp", pos=object_pos(env, "spam"), yaw=yaw)
        if step == 1:
            return PlanStep("reach", pos=env.bin_pos + BIN_REACH_OFFSET + RELEASE_SHIFT)
        if step == 2:
            return PlanStep("release")
        if step == 3:
            return self.push_jello(env, FIRST_PUSH_AIM)
        pair = (step - 4) // 2
        if pair < MAX_PUSHES - 1 and self.push_distance(env) > PUSH_REPEAT_DISTANCE:
            push = self.push_jello(env)
            return PlanStep("reach", pos=push.pos, yaw=push.yaw) if step % 2 == 0 else push
        return None

    def push_jello(self, env: Any, aim: np.ndarray | None = None) -> PlanStep:
        """A push from behind the jello through its centre towards the grey area's centre (+ aim)."""
        jello = object_pos(env, "jello")
        gap = env.push_target[:2] + (0.0 if aim is None else aim) - jello[:2]
        direction = gap / max(np.linalg.norm(gap), 1e-9)
        start = np.append(jello[:2] - PUSH_BACKOFF * direction, env.table_offset[2] + PUSH_HEIGHT)
        travel = gap + (PUSH_BACKOFF - PUSH_CONTACT) * direction
        travel = travel * min(1.0, MAX_PUSH_STEP / max(float(np.max(np.abs(travel))), 1e-9))
        # At the reset yaw: turned wrists hit joint 7's range in the long diagonal sweeps.
        return PlanStep("push", pos=start, yaw=0.0, delta=np.append(travel, 0.0))
