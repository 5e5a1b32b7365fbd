"""`reach` (x, y, z): lift to the safe height, move above the target, descend onto it."""

from __future__ import annotations

import numpy as np

from maple_rl.sim.controller import Command
from maple_rl.sim.primitives.approach import Approach, Phase
from maple_rl.sim.primitives.base import POS, Primitive, RobotState


class Reach(Primitive):
    """Move the end effector to a position; yaw and gripper are held."""

    name = "reach"
    max_steps = 15

    def reset(self, params: np.ndarray, state: RobotState) -> None:
        """Aim at the mapped position, keeping the current yaw."""
        self.goal = self.workspace.to_position(self.name, params[POS])
        self.yaw = state.eef_yaw
        self.approach = Approach(self.workspace, self.goal, yaw=None)
        self.reached = self.approach.update(state) is Phase.REACHED
        self.succeeded = False

    def command(self, state: RobotState) -> Command:
        """The approach target for the current phase; the gripper is left as it is."""
        return Command(self.approach.target(state), self.yaw, 0.0)

    def observe(self, state: RobotState) -> None:
        """Done after a step that started within 2 cm of the target: as in the original, a step is
        judged by the state it started from, so one step more runs after the target is first reached."""
        self.succeeded = self.reached
        self.reached = self.approach.update(state) is Phase.REACHED

    def affordance_point(self) -> np.ndarray:
        """The reach target."""
        return self.goal
