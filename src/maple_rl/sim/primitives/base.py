"""The primitive interface, the parameter slot layout and the workspace that maps parameters.

Every primitive receives the full parameter vector (size P = the largest primitive's) in [-1, 1]
and reads its own slots, as the original code does:

| slot | atomic | reach, reach_osc | grasp | push | align | release |
|---|---|---|---|---|---|---|
| 0-2 | dx, dy, dz (x 0.05 m) | x, y, z | x, y, z | x, y, z (start) | x, y, z | - |
| 3 | dyaw (x 0.5 rad) | - | yaw | yaw | yaw | - |
| 4 | gripper (binarised) | - | - | dx (x 0.25 m) | - | - |
| 5 | - | - | - | dy (x 0.25 m) | - | - |
| 6 | - | - | - | dz (x 0.05 m) | - | - |

(reach goes via the safe height, reach_osc straight to the target; Door uses reach_osc.)

A task may fill only some slots (`Task.param_slots`): Wipe, position-only without gripper joints as
in the original (OSC_POSITION, WipingGripper), has P = 6: slots 0-2 and the push displacement 4-6.

Positions map linearly into the task's workspace bounds (per primitive where a task overrides
them); yaw maps linearly onto [-pi/2, pi/2] about the reset (gripper-down) orientation.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np

from maple_rl.sim.controller import YAW_LIMIT, Command

PARAM_DIM = 7
POS = slice(0, 3)
YAW = 3
GRIPPER = 4
PUSH_DELTA = slice(4, 7)

# The original's thresholds (docs/original_code.md#step-budgets-bounds-and-thresholds).
REACH_THRESHOLD = 0.02  # m: "reached" for reach, grasp and push
YAW_THRESHOLD = 0.20  # rad: yaw counts as reached within this


@dataclass(frozen=True)
class RobotState:
    """What a primitive sees of the robot after each low-level step."""

    eef_pos: np.ndarray
    eef_yaw: float
    gripper_qpos: np.ndarray


@dataclass(frozen=True)
class Workspace:
    """Where primitive targets may lie: bounds (per primitive), safe height, and controller limits."""

    low: tuple[float, float, float]
    high: tuple[float, float, float]
    lift_height: float = 0.95
    position_limits: tuple[tuple[float, float, float], tuple[float, float, float]] = (
        (-0.30, -0.30, 0.75),
        (0.15, 0.30, 1.15),
    )
    # primitive name -> (low, high) replacing the base bounds, e.g. grasp/push z in [0.80, 0.85]
    overrides: dict[str, tuple[tuple[float, ...], tuple[float, ...]]] = field(default_factory=dict)

    def bounds(self, primitive: str) -> tuple[np.ndarray, np.ndarray]:
        """(low, high) of the target positions of `primitive`."""
        low, high = self.overrides.get(primitive, (self.low, self.high))
        return np.asarray(low, dtype=float), np.asarray(high, dtype=float)

    def to_position(self, primitive: str, unit: np.ndarray) -> np.ndarray:
        """Map a normalised position in [-1, 1]^3 into the primitive's bounds."""
        low, high = self.bounds(primitive)
        return low + (np.clip(unit, -1.0, 1.0) + 1.0) / 2.0 * (high - low)

    def to_unit(self, primitive: str, position: np.ndarray) -> np.ndarray:
        """Inverse of `to_position`: the normalised parameters that aim at `position`."""
        low, high = self.bounds(primitive)
        return np.clip(2.0 * (np.asarray(position) - low) / (high - low) - 1.0, -1.0, 1.0)

    def clip_goal(self, position: np.ndarray) -> np.ndarray:
        """Clip an OSC position goal to the controller's position limits."""
        low, high = self.position_limits
        return np.clip(position, low, high)


def yaw_from_unit(value: float) -> float:
    """Map a normalised yaw parameter in [-1, 1] onto [-pi/2, pi/2]."""
    return float(np.clip(value, -1.0, 1.0) * YAW_LIMIT)


def yaw_to_unit(yaw: float) -> float:
    """Inverse of `yaw_from_unit` (yaw folded into the gripper's half-turn symmetry first)."""
    folded = (yaw + np.pi / 2) % np.pi - np.pi / 2
    return float(np.clip(folded / YAW_LIMIT, -1.0, 1.0))


def yaw_error(yaw: float, goal: float) -> float:
    """Absolute angular difference between two yaws, in [0, pi]."""
    return float(abs((yaw - goal + np.pi) % (2 * np.pi) - np.pi))


class Primitive(ABC):
    """A small closed-loop state machine that issues low-level commands until it is done.

    Use: `reset(params, state)`, then repeatedly `command(state)` -> apply it for one
    low-level step -> `observe(new_state)`, until `done` (success) or `max_steps` commands.
    """

    name: ClassVar[str]
    max_steps: ClassVar[int]

    def __init__(self, workspace: Workspace) -> None:
        self.workspace = workspace
        self.succeeded = False

    @abstractmethod
    def reset(self, params: np.ndarray, state: RobotState) -> None:
        """Start executing with normalised `params` (full P-vector) from `state`."""

    @abstractmethod
    def command(self, state: RobotState) -> Command:
        """The next low-level command."""

    @abstractmethod
    def observe(self, state: RobotState) -> None:
        """Update the state machine after one low-level step."""

    @property
    def done(self) -> bool:
        """True once the primitive has reached its goal."""
        return self.succeeded

    def affordance_point(self) -> np.ndarray | None:
        """The world point the affordance score is computed at (None: always afforded)."""
        return None
