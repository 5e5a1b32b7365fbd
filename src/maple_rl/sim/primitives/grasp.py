"""`grasp` (x, y, z, yaw): reach the pre-grasp pose with the gripper open, then close it there.

As in the original, the gripper closes from the first step the pose is reached on, for 5 steps
(its 2 REACHED and 3 GRASPED steps); the command ramps closed over 4 of them (`sim.gripper`).
"""

from __future__ import annotations

import numpy as np

from maple_rl.sim.controller import Command
from maple_rl.sim.primitives.approach import Approach, Phase
from maple_rl.sim.primitives.base import POS, YAW, Primitive, RobotState, yaw_from_unit

# Steps closing at the pose from the first one it is reached on (original: 2 REACHED + 3 GRASPED).
CLOSE_STEPS = 5


class Grasp(Primitive):
    """Approach a pose at a yaw with the gripper open and close the gripper there."""

    name = "grasp"
    max_steps = 20

    def reset(self, params: np.ndarray, state: RobotState) -> None:
        """Aim at the mapped pose; close from the first step it is reached on."""
        self.goal = self.workspace.to_position(self.name, params[POS])
        self.yaw = yaw_from_unit(params[YAW])
        self.approach = Approach(self.workspace, self.goal, yaw=self.yaw)
        self.reached = self.approach.update(state) is Phase.REACHED
        self.close_steps = 0
        self.succeeded = False

    def command(self, state: RobotState) -> Command:
        """Open while approaching, closing at the pose once it is reached."""
        if self.reached:
            return Command(self.goal, self.yaw, 1.0)
        return Command(self.approach.target(state), self.yaw, -1.0)

    def observe(self, state: RobotState) -> None:
        """Count the closing steps; done after CLOSE_STEPS of them."""
        if self.reached:
            self.close_steps += 1
        else:
            self.reached = self.approach.update(state) is Phase.REACHED
        self.succeeded = self.close_steps >= CLOSE_STEPS

    def affordance_point(self) -> np.ndarray:
        """The grasp position."""
        return self.goal
