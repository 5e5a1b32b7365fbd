"""`release`: open the gripper (the original's `open`) for a fixed number of steps."""

from __future__ import annotations

import numpy as np

from maple_rl.sim.controller import Command
from maple_rl.sim.primitives.base import Primitive, RobotState


class Release(Primitive):
    """Open the gripper with a zero motion command: each step's goal is the pose of that step."""

    name = "release"
    max_steps = 4

    def reset(self, params: np.ndarray, state: RobotState) -> None:
        """Start counting steps."""
        self.steps = 0
        self.succeeded = False

    def command(self, state: RobotState) -> Command:
        """Open, aiming at the current pose (the original's zero delta)."""
        return Command(state.eef_pos.copy(), state.eef_yaw, -1.0)

    def observe(self, state: RobotState) -> None:
        """Complete after exactly `max_steps` steps."""
        self.steps += 1
        self.succeeded = self.steps >= self.max_steps
