"""The Panda gripper as the original code drove it: a command that ramps on every physics substep.

robosuite 1.1 (MAPLE's fork) formats the gripper action on every 2 ms substep, moving the
normalised command by 0.01 toward open (-1) or closed (+1) each time: 0.5 per 10 Hz control step,
so four control steps from fully open to fully closed. robosuite 1.5 formats it once per control
step (0.2 a step). `GripperRamp` restores the original rule on robosuite's own stepping, as the
gripper controller's interpolator (robosuite calls it on every substep); the fast path
(`sim.fast_path`) runs the same rule inside its kernel.
"""

from __future__ import annotations

from typing import Any

import numpy as np

RAMP_PER_SUBSTEP = 0.01  # robosuite 1.1 PandaGripper.speed, applied on every physics substep
# The fork's finger joints have no armature or friction loss (robosuite 1.5: armature 1 and
# frictionloss 1) and its actuators kp 1e6 (robosuite 1.5: 1000), both with the same 20 N force limit.
# At MuJoCo's 2 ms Euler step a finger (0.11 kg, joint damping 100) is linearly stable only for
# kp below about 2e5; at 1e6 it chatters at the force limit wherever it reaches its target. 1e5
# tracks the ramp as closely as the fork's fingers do and grips with the full 20 N once it squeezes
# an object by 0.2 mm, without the chatter (docs/fidelity.md#gripper-and-primitives, "Finger actuators").
FINGER_KP = 1e5


class GripperRamp:
    """The normalised command of a gripper's actuators, moved a fixed amount on every substep.

    Installed as the interpolator of robosuite's gripper controller (`install`), which then takes
    its output instead of the once-per-step formatted action.
    """

    order = 1  # robosuite's controllers read interpolators of order 1 with get_interpolated_goal

    def __init__(self, actuators: int) -> None:
        self.value = np.zeros(actuators)  # robosuite's reset command: half open
        self.step = np.zeros(actuators)  # change per substep

    def reset(self) -> None:
        """The command after an env reset (0: half open, as robosuite resets it)."""
        self.value[:] = 0.0
        self.step[:] = 0.0

    def command(self, gripper: float) -> None:
        """Ramp toward open (gripper < 0), closed (> 0), or hold (0) from the next substep on."""
        # The Panda's two actuators move in opposite directions: finger 1 opens toward +, finger 2 toward -.
        self.step[:] = RAMP_PER_SUBSTEP * np.sign(gripper) * np.array([-1.0, 1.0])[: len(self.step)]

    # -- robosuite's interpolator interface ---------------------------------------------------------
    def set_goal(self, goal: np.ndarray) -> None:
        """robosuite's formatted action is ignored: `command` sets the direction."""

    def get_interpolated_goal(self) -> np.ndarray:
        """One substep: move the command and return it (robosuite's gripper controller calls this)."""
        np.clip(self.value + self.step, -1.0, 1.0, out=self.value)
        return self.value.copy()

    def install(self, sim_env: Any, arm: str = "right") -> None:
        """Make the live gripper controller of `sim_env`'s robot use this ramp (after every reset)."""
        robot = sim_env.robots[0]
        robot.part_controllers[robot.get_gripper_name(arm)].interpolator = self


def stiffen_fingers(sim_env: Any, arm: str = "right") -> None:
    """Give the Panda's fingers a stiff position servo like the fork's (no armature or friction loss)."""
    robot = sim_env.robots[0]
    model = sim_env.sim.model._model
    actuators = robot._ref_actuators_indexes_dict[robot.get_gripper_name(arm)]
    model.actuator_gainprm[actuators, 0] = FINGER_KP
    model.actuator_biasprm[actuators, 1] = -FINGER_KP
    dofs = robot._ref_gripper_joint_vel_indexes[arm]
    model.dof_armature[dofs] = 0.0
    model.dof_frictionloss[dofs] = 0.0
