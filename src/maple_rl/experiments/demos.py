"""Demonstrations in robomimic's HDF5 layout, rolled out by a task's scripted plan or a trained policy.

Layout (robomimic's): `data` with attributes `total` (rows in all demos) and `env_args` (JSON), then
`data/demo_K` with `actions`, `rewards`, `dones`, `states` (MuJoCo's flat state before each row),
`obs/<key>` and `next_obs/<key>` and the attributes `num_samples`, `model_file` (the scene's MJCF)
and `seed` (the reset seed). Two levels:

- `primitive`: one row per primitive; the action is MAPLE's flat action `[one-hot (K) | parameters
  (P)]` (`sim.wrappers.flatten_action`), the reward the env's.
- `low`: one row per 10 Hz control step; the action is the 7-d absolute OSC_POSE command robosuite's
  `env.step` receives under `sim.controller.yaw_osc_config` (world position, axis-angle, gripper
  -1 open / +1 close / 0 hold), the reward the task reward after that step (no affordance penalty).
  `replay_low_level` replays such actions through robosuite's own `env.step`.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import h5py
import numpy as np
from tqdm import tqdm

import maple_rl
from maple_rl.errors import UserError
from maple_rl.sim.controller import CONTROL_FREQ
from maple_rl.sim.env import ROBOT_KEYS, PrimitiveEnv
from maple_rl.sim.wrappers import flatten_action

LEVELS = ("primitive", "low")
MAX_ATTEMPTS_PER_DEMO = 10  # rollouts tried per requested demo before giving up


def observation_dict(env: PrimitiveEnv) -> dict[str, np.ndarray]:
    """The env's observation split by key: robot keys as robosuite names them, then `object`."""
    obs = env.sim_env._get_observations(force_update=True)
    keys = {key: np.asarray(obs[key], np.float32) for key in ROBOT_KEYS if key in obs}
    return {**keys, "object": np.asarray(env.task.object_state(env.sim_env, obs), np.float32)}


def flat_state(env: PrimitiveEnv) -> np.ndarray:
    """MuJoCo's flat state (time, qpos, qvel), as robomimic stores it."""
    return np.asarray(env.sim_env.sim.get_state().flatten(), np.float64)


@dataclass
class Trajectory:
    """One episode's rows at one level, before they are written."""

    seed: int
    states: list[np.ndarray] = field(default_factory=list)  # one more than rows: the last is the end
    obs: list[dict[str, np.ndarray]] = field(default_factory=list)  # likewise
    actions: list[np.ndarray] = field(default_factory=list)
    rewards: list[float] = field(default_factory=list)
    success: bool = False

    def add(self, env: PrimitiveEnv, action: np.ndarray, reward: float) -> None:
        """Append a row that took `action` and earned `reward`, ending in the env's current state.

        Actions stay float64: a float32-rounded OSC goal can tip a grasp the other way on replay."""
        self.actions.append(np.asarray(action, np.float64))
        self.rewards.append(float(reward))
        self.states.append(flat_state(env))
        self.obs.append(observation_dict(env))


def _policy(run: str | Path, task: str) -> tuple[Any, dict[str, Any]]:
    """A trained run's agent and env options; its task must be `task`."""
    from maple_rl.training.setup import read_run_config  # deferred: imports torch

    cfg = read_run_config(Path(run))
    if cfg.env.task != task:
        raise UserError(f"the run {run} was trained on {cfg.env.task!r}, not {task!r}")
    if any(getattr(cfg.prior, name) is not None for name in ("sequence", "file", "gestures")) and (
        cfg.prior.as_input
    ):
        raise UserError(f"the run {run} sees its prior as input; demos support runs without prior input")
    return maple_rl.load_agent(run), cfg.env.options()


def rollout(
    env: PrimitiveEnv,
    seed: int,
    level: str,
    noise: float = 0.0,
    agent: Any = None,
    rng: np.random.Generator | None = None,
) -> Trajectory:
    """One episode of the scripted plan (or `agent`, deterministic) until success or the horizon."""
    obs, _ = env.reset(seed=seed)
    trajectory = Trajectory(seed=seed, states=[flat_state(env)], obs=[observation_dict(env)])
    rng = rng if rng is not None else np.random.default_rng(seed)

    def record_control_step() -> None:
        stages = env.task.stage_rewards(env.sim_env)
        action = env.last_command.to_osc_action()[: env.sim_env.action_dim]
        trajectory.add(env, action, env.reward_scale * env.task.reward(stages, env.multipliers))

    if level == "low":
        env.control_step_hooks.append(record_control_step)
    try:
        step = 0
        while True:
            if agent is not None:
                index, params, _ = agent.act(obs, deterministic=True)
            else:
                plan_step = env.task.plan_step(env.sim_env, step)
                if plan_step is None:
                    break
                index, params = env.encode(plan_step)
                if noise:
                    params = np.clip(params + rng.normal(0.0, noise, params.shape), -1.0, 1.0)
            obs, reward, terminated, truncated, info = env.step((index, params))
            if level == "primitive":
                trajectory.add(env, flatten_action(index, params, len(env.primitive_names)), reward)
            step += 1
            if info["success"] or terminated or truncated:
                break
    finally:
        if level == "low":
            env.control_step_hooks.remove(record_control_step)
    trajectory.success = bool(env.task.success(env.sim_env))
    return trajectory


def record_demos(
    task: str,
    episodes: int,
    out: str | Path,
    level: str = "primitive",
    clutter: str = "none",
    noise: float = 0.0,
    policy: str | Path | None = None,
    seed: int = 0,
    keep_failures: bool = False,
) -> dict[str, Any]:
    """Roll out `episodes` demos (successful ones only unless `keep_failures`) into `out` (HDF5).

    Seeds seed, seed + 1, ... are tried, at most MAX_ATTEMPTS_PER_DEMO per requested demo; the
    summary says how many were written and tried.
    """
    if level not in LEVELS:
        raise UserError(f"unknown level {level!r}; valid: {', '.join(LEVELS)}")
    if episodes < 1:
        raise UserError(f"episodes must be a positive integer, got {episodes}")
    if not 0.0 <= noise <= 2.0:
        raise UserError(f"noise is the std of the parameters' Gaussian noise, in [0, 2]; got {noise}")
    if policy is not None and noise:
        raise UserError("noise perturbs the scripted plan; leave it at 0 with a policy")
    agent, options = (None, {}) if policy is None else _policy(policy, task)
    options["clutter"] = clutter
    env = maple_rl.make(task, **options)
    kept: list[Trajectory] = []
    attempts = 0
    bar = tqdm(total=episodes, unit="demo", disable=None, leave=False, dynamic_ncols=True)
    try:
        rng = np.random.default_rng(seed)
        while len(kept) < episodes and attempts < MAX_ATTEMPTS_PER_DEMO * episodes:
            trajectory = rollout(env, seed + attempts, level, noise, agent, rng)
            attempts += 1
            if trajectory.success or keep_failures:
                kept.append(trajectory)
                bar.update()
        env_args = {
            "env_name": type(env.sim_env).__name__,
            "type": 1,  # robomimic's EnvType.ROBOSUITE_TYPE
            "env_kwargs": {
                "robots": "Panda",
                "controller_configs": env.sim_env.robots[0].composite_controller_config,
                "control_freq": CONTROL_FREQ,
            },
            "maple_rl": {
                "task": task,
                "level": level,
                "primitives": env.primitive_names,
                "options": {key: str(value) for key, value in options.items()},
                "noise": noise,
                "policy": None if policy is None else str(policy),
            },
        }
        write_hdf5(out, kept, env_args, env.sim_env.sim.model.get_xml())
    finally:
        bar.close()
        env.close()
    return {
        "task": task,
        "level": level,
        "out": str(out),
        "demos": len(kept),
        "requested": episodes,
        "attempts": attempts,
        "successes": sum(t.success for t in kept),
        "samples": sum(len(t.actions) for t in kept),
    }


def write_hdf5(path: str | Path, trajectories: list[Trajectory], env_args: dict, model_xml: str) -> None:
    """Write `trajectories` in robomimic's layout (see the module docstring)."""
    with h5py.File(path, "w") as file:
        data = file.create_group("data")
        for number, trajectory in enumerate(trajectories):
            rows = len(trajectory.actions)
            demo = data.create_group(f"demo_{number}")
            demo.attrs["num_samples"] = rows
            demo.attrs["model_file"] = model_xml
            demo.attrs["seed"] = trajectory.seed
            demo.create_dataset("actions", data=np.stack(trajectory.actions))
            demo.create_dataset("rewards", data=np.asarray(trajectory.rewards, np.float64))
            dones = np.zeros(rows, np.int64)
            dones[-1] = 1
            demo.create_dataset("dones", data=dones)
            demo.create_dataset("states", data=np.stack(trajectory.states[:-1]))
            for key in trajectory.obs[0]:
                demo.create_dataset(f"obs/{key}", data=np.stack([o[key] for o in trajectory.obs[:-1]]))
                demo.create_dataset(f"next_obs/{key}", data=np.stack([o[key] for o in trajectory.obs[1:]]))
        data.attrs["total"] = sum(len(t.actions) for t in trajectories)
        data.attrs["env_args"] = json.dumps(env_args)


def replay_low_level(env: PrimitiveEnv, seed: int, state: np.ndarray, actions: np.ndarray) -> np.ndarray:
    """The flat states after each low-level action, replayed with robosuite's `env.step` from `state`
    (after a reset with the demo's `seed`, so that the controllers start as when it was recorded).

    The env ramps the gripper command on every substep as the original did (`sim.gripper`), not by
    robosuite 1.5's 0.2 per step, so the replay sets the ramp's direction the same way before each step.
    """
    env.reset(seed=int(seed))
    sim = env.sim_env.sim
    sim.set_state_from_flattened(state)
    sim.forward()
    states = []
    for action in np.asarray(actions, np.float64):
        env.command_gripper(float(action[-1]) if env.sim_env.action_dim > 6 else 0.0)
        env.sim_env.step(action[: env.sim_env.action_dim])
        states.append(flat_state(env))
    return np.stack(states)
