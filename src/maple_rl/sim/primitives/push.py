"""`push` (x, y, z, yaw, dx, dy, dz): reach a start pose, then move by a displacement, gripper closed."""

from __future__ import annotations

import numpy as np

from maple_rl.sim.controller import Command
from maple_rl.sim.primitives.approach import Approach, Phase
from maple_rl.sim.primitives.base import (
    POS,
    PUSH_DELTA,
    REACH_THRESHOLD,
    YAW,
    Primitive,
    RobotState,
    yaw_from_unit,
)

# The original's displacement scale (docs/original_code.md#action-layout-and-primitives).
DELTA_SCALE = np.array([0.25, 0.25, 0.05])  # m per unit displacement parameter


class Push(Primitive):
    """Approach the start point with a closed gripper, then sweep by the displacement."""

    name = "push"
    max_steps = 20

    def reset(self, params: np.ndarray, state: RobotState) -> None:
        """Aim at the start pose; the end point is start + scaled displacement."""
        self.start = self.workspace.to_position(self.name, params[POS])
        # As in the original, the end point is not clipped: the controller's limits clip the goal
        # commanded, so a push aimed outside them never reaches its end and runs all its steps.
        self.end = self.start + DELTA_SCALE * np.clip(params[PUSH_DELTA], -1, 1)
        self.yaw = yaw_from_unit(params[YAW])
        self.approach = Approach(self.workspace, self.start, yaw=self.yaw)
        self.pushing = self.approach.update(state) is Phase.REACHED
        self.at_end = False
        self.succeeded = False

    def command(self, state: RobotState) -> Command:
        """Approach target until the start is reached, the end point afterwards."""
        target = self.workspace.clip_goal(self.end) if self.pushing else self.approach.target(state)
        return Command(target, self.yaw, 1.0)

    def observe(self, state: RobotState) -> None:
        """Switch to pushing at the start point; done after a step that started within 2 cm of the end
        point (as in the original, a step is judged by the state it started from)."""
        self.succeeded = self.at_end
        if self.pushing:
            self.at_end = bool(np.linalg.norm(state.eef_pos - self.end) <= REACH_THRESHOLD)
        else:
            self.pushing = self.approach.update(state) is Phase.REACHED

    def affordance_point(self) -> np.ndarray:
        """The start point of the push."""
        return self.start
