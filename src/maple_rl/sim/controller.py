"""MAPLE's position-and-yaw operational-space controller on robosuite 1.5's OSC.

The original code used an OSC_POSITION_YAW controller: position and yaw are commanded, roll and
pitch are held so that the gripper points straight down. robosuite 1.5's OSC_POSE accepts absolute
world-frame goals (`input_type="absolute"`, `input_ref_frame="world"`), so every low-level action
here is an absolute goal: primitives give absolute targets, the atomic primitive adds its deltas
to the current pose before commanding (see `primitives.atomic`). Tasks without yaw control (the
original's OSC_POSITION: Door, Wipe) command no orientation of their own: every goal holds the
orientation the end effector had at reset, as the original's position-only controller keeps it.
"""

from __future__ import annotations

import copy
from dataclasses import dataclass

import numpy as np

# Gripper pointing down with its fingers closing along world y (robosuite's Panda reset frame):
# columns are the end-effector axes expressed in the world frame.
DOWN = np.array([[0.0, 1.0, 0.0], [1.0, 0.0, 0.0], [0.0, 0.0, -1.0]])

# MAPLE's yaw range is about pi wide, centred on the reset orientation
# (docs/original_code.md#controller, "Yaw mapping").
YAW_LIMIT = np.pi / 2
KP = 150.0
# Largest yaw change commanded per control step. Sending a yaw goal far from the current yaw makes
# robosuite 1.5's OSC swing the wrist into joint 6's limit (docs/fidelity.md#gripper-and-primitives,
# "Yaw rate"); the original's atomic yaw step is 0.5 rad.
MAX_YAW_STEP = 0.3
CONTROL_FREQ = 10  # Hz, as in the original code (50 physics substeps of 2 ms)


def yaw_osc_config(kp: float = KP) -> dict:
    """robosuite composite-controller config: Panda OSC_POSE, absolute world goals, critically damped."""
    from maple_rl.sim.robosuite_setup import import_robosuite

    import_robosuite()
    from robosuite.controllers import load_composite_controller_config

    config = copy.deepcopy(load_composite_controller_config(robot="Panda"))
    arm = config["body_parts"]["right"]
    arm.update(
        type="OSC_POSE",
        input_type="absolute",
        input_ref_frame="world",
        kp=kp,
        damping_ratio=1.0,
        uncouple_pos_ori=True,
        position_limits=None,
        orientation_limits=None,
        interpolation=None,
    )
    return config


def yaw_rotation(yaw: float) -> np.ndarray:
    """Rotation matrix of the down-pointing gripper turned by `yaw` about world z."""
    c, s = np.cos(yaw), np.sin(yaw)
    return np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]) @ DOWN


def yaw_of(rotation: np.ndarray) -> float:
    """Yaw of an end-effector rotation matrix relative to `DOWN`, in (-pi, pi]."""
    relative = rotation @ DOWN.T
    return float(np.arctan2(relative[1, 0], relative[0, 0]))


def limited_yaw(goal: float, current: float) -> float:
    """The yaw to command this step: toward `goal`, at most MAX_YAW_STEP away from `current`."""
    difference = (goal - current + np.pi) % (2 * np.pi) - np.pi
    return float(current + np.clip(difference, -MAX_YAW_STEP, MAX_YAW_STEP))


def rotvec_of(rotation: np.ndarray) -> np.ndarray:
    """Axis-angle vector of a rotation matrix (what robosuite's absolute OSC expects)."""
    cos_angle = np.clip((np.trace(rotation) - 1.0) / 2.0, -1.0, 1.0)
    angle = np.arccos(cos_angle)
    if angle < 1e-9:
        return np.zeros(3)
    if np.pi - angle < 1e-6:
        # Near a half turn the skew part vanishes; take the axis from the diagonal.
        axis = np.sqrt(np.maximum((np.diag(rotation) + 1.0) / 2.0, 0.0))
        k = int(np.argmax(axis))
        signs = np.sign(rotation[k] + rotation[:, k])
        signs[k] = 1.0
        return angle * axis * signs
    skew = np.array(
        [rotation[2, 1] - rotation[1, 2], rotation[0, 2] - rotation[2, 0], rotation[1, 0] - rotation[0, 1]]
    )
    return angle * skew / (2.0 * np.sin(angle))


@dataclass
class Command:
    """One low-level command: absolute position goal, absolute yaw, gripper (-1 open, +1 close, 0 hold);
    `orientation`, where set, is the orientation goal instead of the down-pointing gripper at `yaw`."""

    pos: np.ndarray
    yaw: float
    gripper: float
    orientation: np.ndarray | None = None

    def rotation(self) -> np.ndarray:
        """The orientation goal as a rotation matrix (end-effector axes in the world frame)."""
        return yaw_rotation(self.yaw) if self.orientation is None else self.orientation

    def to_osc_action(self) -> np.ndarray:
        """The 7-d action of robosuite's Panda BASIC controller: position, axis-angle, gripper."""
        return np.concatenate([self.pos, rotvec_of(self.rotation()), [self.gripper]])
