"""`toy_point`: a tiny parameterised-action task with the primitive-env contract, in pure numpy.

A point in the square [-1, 1]^2 must reach an observed goal and press there. Two primitives:
`move` (params: the absolute target (x, y); it takes one low-level step per 0.2 of distance) and
`press` (no params used; one low-level step; solves the task when the point is within 0.15 of the
goal). Once solved the task stays solved, as Lift's cube stays lifted, so the episode goes on to
its horizon and the learner sees a Markov reward. It exists so the learner and the training loop
can be tested in seconds.
"""

from __future__ import annotations

import math
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium import spaces

from maple_rl.errors import UserError

PRIMITIVE_NAMES = ("move", "press")
PARAM_DIM = 2
GOAL_TOLERANCE = 0.15  # press succeeds within this distance of the goal
MOVE_STEP_LENGTH = 0.2  # distance one low-level step of `move` covers
# Stage weights (reach, press) per reward_multipliers choice; "uniform" weighs both stages alike.
STAGE_MULTIPLIERS = {"maple": (0.5, 1.0), "robosuite": (0.5, 1.0), "uniform": (1.0, 1.0)}


class ToyPointEnv(gym.Env):
    """A 2-D point that must `move` onto an observed goal, then `press`."""

    metadata: dict[str, Any] = {"render_modes": []}

    def __init__(
        self,
        primitives: tuple[str, ...] | None = None,
        horizon: int = 10,
        horizon_unit: str = "primitives",
        reward_scale: float = 5.0,
        affordance_penalty: float = 15.0,
        affordance_formula: str = "maple",
        reward_multipliers: str = "maple",
        clutter: str = "none",
        sim_path: str = "fast",
        render: bool = False,
    ) -> None:
        self.primitive_names = list(primitives) if primitives is not None else list(PRIMITIVE_NAMES)
        unknown = [name for name in self.primitive_names if name not in PRIMITIVE_NAMES]
        if unknown or not self.primitive_names or len(set(self.primitive_names)) != len(self.primitive_names):
            raise UserError(
                f"toy_point primitives must be distinct names from {list(PRIMITIVE_NAMES)}, "
                f"got {self.primitive_names}"
            )
        _check_choice("horizon_unit", horizon_unit, ("steps", "primitives"))
        _check_choice("affordance_formula", affordance_formula, ("maple", "thesis"))
        _check_choice("reward_multipliers", reward_multipliers, tuple(STAGE_MULTIPLIERS))
        _check_choice("clutter", clutter, ("none",), why="toy_point has no objects to clutter")
        _check_choice("sim_path", sim_path, ("fast", "robosuite"))
        if render:
            raise UserError("toy_point cannot render; pass render=False")
        if int(horizon) < 1:
            raise UserError(f"horizon must be a positive integer, got {horizon}")
        self.horizon = int(horizon)
        self.horizon_unit = horizon_unit
        self.reward_scale = float(reward_scale)
        self.affordance_penalty = float(affordance_penalty)
        self.affordance_formula = affordance_formula
        self.stage_multipliers = STAGE_MULTIPLIERS[reward_multipliers]
        self.param_dim = PARAM_DIM
        self.action_space = spaces.Tuple(
            (
                spaces.Discrete(len(self.primitive_names)),
                spaces.Box(-1.0, 1.0, (PARAM_DIM,), np.float32),
            )
        )
        # obs: point (x, y), goal (x, y), solved flag
        self.observation_space = spaces.Box(-np.inf, np.inf, (5,), np.float32)
        self._point = np.zeros(2)
        self._goal = np.zeros(2)
        self._solved = False
        self._steps_used = 0
        self._primitives_used = 0

    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start a new episode: random point and goal; reproducible for a given seed."""
        super().reset(seed=seed)
        self._point = self.np_random.uniform(-1.0, 1.0, 2)
        self._goal = self.np_random.uniform(-0.8, 0.8, 2)
        self._solved = False
        self._steps_used = 0
        self._primitives_used = 0
        return self._obs(), {}

    def step(self, action: tuple[int, np.ndarray]) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Execute one primitive to completion (or until the low-level horizon cuts it)."""
        k, params = int(action[0]), np.clip(np.asarray(action[1], dtype=np.float64), -1.0, 1.0)
        if not 0 <= k < len(self.primitive_names):
            raise ValueError(f"primitive index {k} out of range 0..{len(self.primitive_names) - 1}")
        name = self.primitive_names[k]
        remaining = self.horizon - self._steps_used if self.horizon_unit == "steps" else math.inf
        if name == "move":
            affordance = 1.0  # like MAPLE's reach: any target is a sensible move
            distance = float(np.linalg.norm(params - self._point))
            needed = max(1, math.ceil(distance / MOVE_STEP_LENGTH))
            steps = int(min(needed, remaining))
            cut = steps < needed
            self._point = self._point + (params - self._point) * (steps / needed)
        else:
            affordance = self._press_affordance()
            steps, cut = 1, False
            self._solved = self._solved or self._goal_distance() <= GOAL_TOLERANCE
        self._steps_used += steps
        self._primitives_used += 1

        reach_reward = 1.0 - math.tanh(5.0 * self._goal_distance())
        stage_rewards = {"reach": reach_reward, "press": float(self._solved)}
        task_reward = max(w * r for w, r in zip(self.stage_multipliers, stage_rewards.values(), strict=True))
        reward = self.reward_scale * task_reward - self.affordance_penalty * (1.0 - affordance)
        used = self._steps_used if self.horizon_unit == "steps" else self._primitives_used
        info = {
            "primitive": name,
            "target": params.copy() if name == "move" else None,
            "low_level_steps": steps,
            "affordance": affordance,
            "aff_success": affordance >= 1.0,
            "success": self._solved,
            "task_reward": task_reward,
            "stage_rewards": stage_rewards,
            "stage_success": {"reach": self._goal_distance() <= GOAL_TOLERANCE, "press": self._solved},
            "cut": cut,
        }
        return self._obs(), float(reward), False, used >= self.horizon, info

    def _goal_distance(self) -> float:
        return float(np.linalg.norm(self._point - self._goal))

    def _press_affordance(self) -> float:
        # The keypoint is the goal, the "parameter" is where the point is when pressing.
        if self.affordance_formula == "maple":
            excess = np.maximum(np.abs(self._point - self._goal) - GOAL_TOLERANCE, 0.0).sum()
            return 1.0 if excess == 0.0 else float(1.0 - math.tanh(10.0 * excess))
        return float(1.0 - math.tanh(max(self._goal_distance() - GOAL_TOLERANCE, 0.0)))

    def _obs(self) -> np.ndarray:
        return np.array([*self._point, *self._goal, float(self._solved)], dtype=np.float32)


def _check_choice(option: str, value: str, valid: tuple[str, ...], why: str = "") -> None:
    if value not in valid:
        reason = f" ({why})" if why else ""
        raise UserError(f"{option} must be one of {', '.join(valid)}{reason}; got {value!r}")


def make_toy_point(**options: Any) -> ToyPointEnv:
    """Factory registered as `toy_point`."""
    return ToyPointEnv(**options)
