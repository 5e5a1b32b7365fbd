"""The task interface: scene, observation, staged reward, success, affordance keypoints, plan.

A task wraps one robosuite environment. Adding a task is one new module with a `Task` subclass
plus a `register(...)` line in `maple_rl/sim/tasks/__init__.py`.
"""

from __future__ import annotations

from abc import ABC, abstractmethod
from dataclasses import dataclass
from typing import Any, ClassVar

import numpy as np

from maple_rl.errors import UserError
from maple_rl.sim.primitives import MAPLE_PRIMITIVES, Workspace

REWARD_MULTIPLIER_SETS = ("maple", "robosuite", "uniform")

# Affordance thresholds of the original code; tasks override some (docs/original_code.md#affordance-reward).
DEFAULT_THRESHOLDS = {
    "reach": (0.06, 0.06, 0.06),
    "grasp": (0.03, 0.03, 0.03),
    "push": (0.12, 0.12, 0.04),
    "align": (0.06, 0.06, 0.06),
}

# The base workspace of the original code: grasp and push aim at z in [0.80, 0.85].
DEFAULT_WORKSPACE = Workspace(
    low=(-0.30, -0.30, 0.80),
    high=(0.15, 0.30, 0.95),
    overrides={
        "grasp": ((-0.30, -0.30, 0.80), (0.15, 0.30, 0.85)),
        "push": ((-0.30, -0.30, 0.80), (0.15, 0.30, 0.85)),
    },
)


@dataclass(frozen=True)
class PlanStep:
    """One step of a scripted plan: a primitive and its world-frame targets."""

    primitive: str
    pos: np.ndarray | None = None
    yaw: float = 0.0
    delta: np.ndarray | None = None  # push displacement (m) or atomic delta (units of the action)
    gripper: float = 0.0  # atomic only


class Task(ABC):
    """One manipulation task built on a robosuite environment."""

    name: ClassVar[str]
    robosuite_env: ClassVar[str]  # robosuite environment name (or a registered custom one)
    robosuite_kwargs: ClassVar[dict[str, Any]] = {}
    primitives: ClassVar[tuple[str, ...]] = MAPLE_PRIMITIVES
    horizon: ClassVar[int] = 150  # low-level steps, as in the original code
    workspace: ClassVar[Workspace] = DEFAULT_WORKSPACE
    thresholds: ClassVar[dict[str, tuple[float, float, float]]] = DEFAULT_THRESHOLDS
    # set name -> stage name -> multiplier; the reward is normalised by the largest reward possible.
    multipliers: ClassVar[dict[str, dict[str, float]]]
    # set name -> the best task reward in units of reward_scale where it is not 1: the original code
    # pays MAPLE's Stack up to 1.5 and Clean Up up to 2 times reward_scale.
    reward_maxima: ClassVar[dict[str, float]] = {}
    plan: ClassVar[tuple[str, ...]]  # primitive names of the scripted plan (the reference sequence)
    controls_yaw: ClassVar[bool] = True  # False: position-only control, yaw parameters are ignored
    # The original's task-policy entropy scale after the high-entropy phase (MAPLE's train.py
    # `one_hot_factor`); the maple preset's target is this times ln K.
    task_entropy_final: ClassVar[float] = 0.5
    # Which slots of the full parameter layout (primitives/base.py) the action's parameter vector
    # fills, in order; None: all PARAM_DIM of them.
    param_slots: ClassVar[tuple[int, ...] | None] = None
    # Offset from robosuite's grip site to the point that every position of the task (primitive
    # targets, keypoints, controller limits, observed eef position) refers to, in the grip site's frame
    # (the point turns with the gripper).
    eef_offset: ClassVar[tuple[float, float, float]] = (0.0, 0.0, 0.0)

    def configure_scene(self, env: Any) -> None:
        """Adjust the robosuite env once after it is built (e.g. placement ranges); none by default."""
        return None

    def start_primitive(self, env: Any) -> None:
        """Called as each primitive starts, before its first control step; nothing by default."""
        return None

    def threshold(self, primitive: str) -> np.ndarray:
        """Per-axis affordance threshold of `primitive`."""
        return np.asarray(self.thresholds.get(primitive, DEFAULT_THRESHOLDS["reach"]), dtype=float)

    def stage_multipliers(self, which: str) -> dict[str, float]:
        """The staged-reward multipliers of set `which` (maple, robosuite, uniform)."""
        if which not in self.multipliers:
            valid = ", ".join(self.multipliers)
            raise UserError(f"task {self.name!r} has no reward multiplier set {which!r}; valid: {valid}")
        return self.multipliers[which]

    def reward_maximum(self, which: str) -> float:
        """The best task reward of multiplier set `which`, in units of reward_scale."""
        return self.reward_maxima.get(which, 1.0)

    def object_state(self, env: Any, obs: dict[str, np.ndarray]) -> np.ndarray:
        """The task-specific part of the observation (robosuite's `object-state` by default)."""
        return obs["object-state"]

    @abstractmethod
    def keypoints(self, env: Any) -> dict[str, list[np.ndarray] | None]:
        """Affordance keypoints per primitive (missing/None: afforded everywhere; []: nowhere)."""

    @abstractmethod
    def stage_rewards(self, env: Any) -> dict[str, float]:
        """Unweighted stage rewards, each in [0, 1] (Wipe's uncapped force penalty excepted), in order."""

    @abstractmethod
    def reward(self, stages: dict[str, float], multipliers: dict[str, float]) -> float:
        """Combine the stage rewards with the multipliers; normalised so the best state gives 1."""

    @abstractmethod
    def success(self, env: Any) -> bool:
        """Whether the task is solved in the current state."""

    def stage_success(self, env: Any) -> dict[str, bool]:
        """Per-stage success flags (reported in `info` and in staged-success tables)."""
        return {"success": self.success(env)}

    @abstractmethod
    def plan_step(self, env: Any, step: int) -> PlanStep | None:
        """Step `step` of the scripted plan, computed from the current keypoints (None: plan over)."""
