"""The primitive environment: one gymnasium step executes one primitive in a robosuite scene."""

from __future__ import annotations

from collections.abc import Callable
from typing import Any

import gymnasium as gym
import numpy as np

from maple_rl.errors import UserError
from maple_rl.sim.affordance import FORMULAS, affordance_score
from maple_rl.sim.controller import CONTROL_FREQ, Command, limited_yaw, yaw_of, yaw_osc_config
from maple_rl.sim.gripper import GripperRamp, stiffen_fingers
from maple_rl.sim.primitive_runner import run_primitive
from maple_rl.sim.primitives import PARAM_DIM, RobotState, primitive_class
from maple_rl.sim.primitives.base import GRIPPER, POS, PUSH_DELTA, YAW, yaw_to_unit
from maple_rl.sim.robosuite_setup import import_robosuite
from maple_rl.sim.scenes.clutter import cluttered
from maple_rl.sim.tasks.base import REWARD_MULTIPLIER_SETS, PlanStep, Task

HORIZON_UNITS = ("steps", "primitives")
SIM_PATHS = ("fast", "robosuite")  # fast: sim.fast_path; robosuite: its own env.step (reference)
CLUTTER_LEVELS = ("none", "low", "high")
ROBOT_KEYS = ("robot0_eef_pos", "robot0_eef_quat", "robot0_gripper_qpos", "robot0_gripper_qvel")


def _choice(name: str, value: str, valid: tuple[str, ...]) -> str:
    if value not in valid:
        raise UserError(f"unknown {name} {value!r}; valid: {', '.join(valid)}")
    return value


class PrimitiveEnv(gym.Env):
    """A robosuite task driven by MAPLE's behaviour primitives.

    Observation (float32): eef position (3), eef quaternion (4, xyzw), gripper finger positions (2)
    and velocities (2), then the task's object state. Action: `(primitive index, parameters in
    [-1, 1]^P)`. The reward of a step is the task reward after the primitive's last low-level step,
    minus the affordance penalty (computed when the primitive starts).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": CONTROL_FREQ}

    def __init__(
        self,
        task: Task,
        primitives: tuple[str, ...] | list[str] | None = None,
        horizon: int | None = None,
        horizon_unit: str = "steps",
        reward_scale: float = 5.0,
        affordance_penalty: float = 15.0,
        affordance_formula: str = "maple",
        reward_multipliers: str = "maple",
        clutter: str = "none",
        sim_path: str = "fast",
        render: bool = False,
        camera: str = "frontview",
        image_size: int = 256,
        render_mode: str | None = None,
    ) -> None:
        self.task = task
        self.primitive_names = list(primitives or task.primitives)
        self.primitives = [primitive_class(name)(task.workspace) for name in self.primitive_names]
        self.horizon = int(horizon or task.horizon)
        self.horizon_unit = _choice("horizon unit", horizon_unit, HORIZON_UNITS)
        self.reward_scale = float(reward_scale)
        # The original turns the affordance penalty off only for the atomic-only baseline.
        self.affordance_penalty = 0.0 if self.primitive_names == ["atomic"] else float(affordance_penalty)
        self.affordance_formula = _choice("affordance formula", affordance_formula, FORMULAS)
        self.multipliers = task.stage_multipliers(
            _choice("reward multiplier set", reward_multipliers, REWARD_MULTIPLIER_SETS)
        )
        self.reward_maximum = task.reward_maximum(reward_multipliers)  # in units of reward_scale
        self.clutter = _choice("clutter level", clutter, CLUTTER_LEVELS)
        self.sim_path = _choice("sim path", sim_path, SIM_PATHS)
        if render_mode not in (None, *self.metadata["render_modes"]):
            raise UserError(f"unknown render_mode {render_mode!r}; valid: None, 'rgb_array'")
        if int(image_size) < 1:
            raise UserError(f"image_size must be a positive number of pixels, got {image_size}")
        self.camera = camera
        self.image_size = int(image_size)
        # `render=True` is the older spelling of render_mode="rgb_array".
        self.render_mode = "rgb_array" if render else render_mode
        self._slots = list(task.param_slots or range(PARAM_DIM))
        self.param_dim = len(self._slots)
        self._eef_offset = np.asarray(task.eef_offset, dtype=float)  # in the grip site's frame
        # Without yaw control, the orientation every command holds: the end effector's at reset.
        self._held_orientation: np.ndarray | None = None

        suite = import_robosuite()
        env_name, clutter_options = cluttered(task.robosuite_env, self.clutter, task.workspace)
        self.sim_env = suite.make(
            env_name,
            robots="Panda",
            controller_configs=yaw_osc_config(),
            has_renderer=False,
            has_offscreen_renderer=self.render_mode is not None,
            use_camera_obs=False,
            control_freq=CONTROL_FREQ,
            horizon=10**9,
            ignore_done=True,
            reward_shaping=True,
            hard_reset=False,
            lite_physics=True,
            # Model building draws from the env's Generator (e.g. Lift's cube size); a fixed
            # construction seed makes every instance the same scene, so reset(seed) is reproducible
            # across processes (and a resumed run matches an uninterrupted one).
            seed=0,
            **clutter_options,
            **task.robosuite_kwargs,
        )
        task.configure_scene(self.sim_env)
        if self.render_mode is not None and camera not in self.sim_env.sim.model.camera_names:
            raise UserError(
                f"unknown camera {camera!r}; valid: {', '.join(self.sim_env.sim.model.camera_names)}"
            )
        self._robot = self.sim_env.robots[0]
        self._eef_site = self._robot.eef_site_id["right"]
        self._gripper_qpos = list(self._robot._ref_gripper_joint_pos_indexes["right"])
        # The original's gripper command ramps on every substep (a gripper without actuators, Wipe's
        # WipingGripper, has none).
        gripper_name = self._robot.get_gripper_name("right")
        gripper_actuators = len(self._robot._ref_actuators_indexes_dict.get(gripper_name, []))
        self._gripper_ramp = GripperRamp(gripper_actuators) if gripper_actuators else None
        self._fast = None
        if self.sim_path == "fast":
            from maple_rl.sim.fast_path import FastPath  # numba and MuJoCo's C API: the fast path's alone

            self._fast = FastPath(self.sim_env, self._gripper_ramp)
        self._obs = self._reset_sim()
        obs_dim = self._observation().shape[0]
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), np.float32)
        self.action_space = gym.spaces.Tuple(
            (
                gym.spaces.Discrete(len(self.primitives)),
                gym.spaces.Box(-1.0, 1.0, (self.param_dim,), np.float32),
            )
        )
        self._steps = 0
        self._decisions = 0
        # Called after every control step (e.g. to record video frames); `current_primitive` says
        # which primitive is executing, `last_command` what that step commanded (yaw rate-limited).
        self.control_step_hooks: list[Callable[[], None]] = []
        self.current_primitive: str | None = None
        self.last_command: Command | None = None

    # -- gymnasium API -------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None) -> tuple[np.ndarray, dict]:
        """Start an episode; the same seed gives the same scene."""
        super().reset(seed=seed)
        if seed is not None:
            # robosuite's samplers share the env's Generator; reseed it in place.
            self.sim_env.rng.bit_generator.state = np.random.default_rng(seed).bit_generator.state
        self._obs = self._reset_sim()
        self._steps = 0
        self._decisions = 0
        return self._observation(), {"success": self.task.success(self.sim_env)}

    def step(self, action: Any) -> tuple[np.ndarray, float, bool, bool, dict]:
        """Execute one primitive to completion."""
        index, compact = self._parse_action(action)
        params = np.zeros(PARAM_DIM)
        params[self._slots] = compact
        if not self.task.controls_yaw:
            params[YAW] = 0.0  # position-only control (the original's OSC_POSITION): yaw is not commanded
        primitive = self.primitives[index]
        budget = self.horizon - self._steps if self.horizon_unit == "steps" else primitive.max_steps
        state = self._state = self.robot_state()
        primitive.reset(params, state)
        self.task.start_primitive(self.sim_env)
        keypoints = self.task.keypoints(self.sim_env).get(primitive.name)
        target = primitive.affordance_point()
        score, aff_success = affordance_score(
            target,
            keypoints,
            self.task.threshold(primitive.name),
            self.affordance_formula,
        )
        self.current_primitive = primitive.name
        execution = run_primitive(primitive, params, state, self._apply, budget)
        if self._fast is not None:
            self._obs = self._fast.sync()
        self._steps += execution.steps
        self._decisions += 1

        stages = self.task.stage_rewards(self.sim_env)
        task_reward = self.reward_scale * self.reward_maximum * self.task.reward(stages, self.multipliers)
        reward = task_reward - self.affordance_penalty * (1.0 - score)
        used = self._steps if self.horizon_unit == "steps" else self._decisions
        info = {
            "primitive": primitive.name,
            "target": None if target is None else np.array(target, dtype=np.float64),
            "low_level_steps": execution.steps,
            "primitive_completed": execution.completed,
            "affordance": score,
            "aff_success": aff_success,
            "success": self.task.success(self.sim_env),
            "task_reward": task_reward,
            "stage_rewards": stages,
            "stage_success": self.task.stage_success(self.sim_env),
            "cut": execution.cut,
        }
        return self._observation(), float(reward), False, used >= self.horizon, info

    def render(self) -> np.ndarray | None:
        """An RGB frame (image_size square, uint8) from `camera`; None unless render_mode="rgb_array"."""
        if self.render_mode is None:
            return None
        return self.sim_env.sim.render(
            width=self.image_size, height=self.image_size, camera_name=self.camera
        )[::-1]

    def close(self) -> None:
        """Release the simulator."""
        self.sim_env.close()

    # -- helpers -------------------------------------------------------------------------------
    def robot_state(self) -> RobotState:
        """The end effector's position (at the task's reference point), yaw and finger positions."""
        data = self.sim_env.sim.data
        rotation = self._site_rotation()
        return RobotState(
            eef_pos=np.array(data.site_xpos[self._eef_site]) + rotation @ self._eef_offset,
            # Without yaw control every goal holds the reset orientation, and no primitive waits for
            # a yaw (the original's skills skip the check without orientation parameters): yaw 0.
            eef_yaw=yaw_of(rotation) if self._held_orientation is None else 0.0,
            gripper_qpos=np.array(data.qpos[self._gripper_qpos]),
        )

    def encode(self, step: PlanStep) -> tuple[int, np.ndarray]:
        """The action `(index, params)` that executes a world-frame plan step."""
        name = step.primitive
        if name not in self.primitive_names:
            raise ValueError(f"primitive {name!r} is not in this env's set {self.primitive_names}")
        params = np.zeros(PARAM_DIM, dtype=np.float32)
        workspace = self.task.workspace
        if name == "atomic":
            params[:4] = np.asarray(step.delta, dtype=float)[:4] if step.delta is not None else 0.0
            params[GRIPPER] = step.gripper
        elif step.pos is not None:
            params[POS] = workspace.to_unit(name, step.pos)
            params[YAW] = yaw_to_unit(step.yaw)
        if name == "push" and step.delta is not None:
            from maple_rl.sim.primitives.push import DELTA_SCALE

            params[PUSH_DELTA] = np.clip(np.asarray(step.delta) / DELTA_SCALE, -1.0, 1.0)
        return self.primitive_names.index(name), params[self._slots]

    def _reset_sim(self) -> dict:
        self.sim_env.reset()
        if self._gripper_ramp is not None:
            # robosuite rebuilds its controllers on reset; the command restarts half open, as robosuite's.
            self._gripper_ramp.reset()
            self._gripper_ramp.install(self.sim_env)
            stiffen_fingers(self.sim_env)  # the fingers' servo as stiff as the fork's
        # robosuite 1.5's reset computes some observables (NutAssembly's and PickPlace's gripper-relative
        # object pose) before the values they read are cached, so they come out as zeros; the original
        # computed them from the state. A second pass reads them from the state.
        observations = self.sim_env._get_observations(force_update=True)
        self._held_orientation = None if self.task.controls_yaw else self._site_rotation()
        return observations

    def _site_rotation(self) -> np.ndarray:
        """The grip site's current orientation (its axes in the world frame)."""
        return np.array(self.sim_env.sim.data.site_xmat[self._eef_site]).reshape(3, 3)

    def command_gripper(self, gripper: float) -> None:
        """Ramp the gripper toward open (< 0) or closed (> 0), or hold it (0), from the next substep on."""
        if self._gripper_ramp is not None:
            self._gripper_ramp.command(gripper)

    def _apply(self, command: Command) -> RobotState:
        self.command_gripper(command.gripper)
        # The state after the previous control step (or the primitive's start) is still current.
        yaw = limited_yaw(command.yaw, self._state.eef_yaw)
        command = Command(command.pos, yaw, command.gripper, self._held_orientation)
        # The grip site's goal: the reference point's, less its offset at the goal orientation.
        command.pos = command.pos - command.rotation() @ self._eef_offset
        if self._fast is None:
            # A gripper without actuators (Wipe's WipingGripper) takes no gripper entry.
            self._obs, _, _, _ = self.sim_env.step(command.to_osc_action()[: self.sim_env.action_dim])
        else:
            self._fast.step(command)
        self.last_command = command
        for hook in self.control_step_hooks:
            hook()
        self._state = self.robot_state()
        return self._state

    def _observation(self) -> np.ndarray:
        # A gripper without joints (Wipe's WipingGripper) has no qpos/qvel observables.
        robot = [np.asarray(self._obs[key]) for key in ROBOT_KEYS if key in self._obs]
        robot[0] = robot[0] + self._site_rotation() @ self._eef_offset  # eef pos at the reference point
        return np.concatenate(robot + [self.task.object_state(self.sim_env, self._obs)]).astype(np.float32)

    def _parse_action(self, action: Any) -> tuple[int, np.ndarray]:
        try:
            index, params = action
        except (TypeError, ValueError):
            raise ValueError("action must be a pair (primitive index, parameter vector)") from None
        if isinstance(index, (float, np.floating)) and not float(index).is_integer():
            raise ValueError(f"primitive index must be an integer, got {index!r}")
        index = int(index)
        if not 0 <= index < len(self.primitives):
            raise ValueError(
                f"primitive index {index} out of range; this env has {len(self.primitives)} primitives: "
                f"{', '.join(f'{i}={n}' for i, n in enumerate(self.primitive_names))}"
            )
        params = np.asarray(params, dtype=np.float64).reshape(-1)
        if params.shape != (self.param_dim,):
            raise ValueError(f"parameter vector must have {self.param_dim} entries, got {params.shape[0]}")
        if not np.all(np.isfinite(params)):
            raise ValueError(f"action parameters contain NaN or inf: {params.tolist()}")
        return index, np.clip(params, -1.0, 1.0)
