"""`maple-rl bench sim`: the fast primitive path against robosuite's own stepping, same primitives."""

from __future__ import annotations

import argparse
import copy
import time

import mujoco
import numpy as np

import maple_rl
from maple_rl.errors import UserError
from maple_rl.learner.cpu.cpuinfo import cpu_info
from maple_rl.sim.env import PrimitiveEnv

WARMUP_PRIMITIVES = 5  # numba JIT and robosuite's first-use compilation
PATHS = ("fast", "robosuite")


def random_actions(env: PrimitiveEnv, count: int, seed: int) -> list[tuple[int, np.ndarray]]:
    """A fixed random primitive sequence (index, parameters) for `env`'s primitive set."""
    rng = np.random.default_rng(seed)
    return [
        (int(rng.integers(len(env.primitive_names))), rng.uniform(-1, 1, env.param_dim)) for _ in range(count)
    ]


def physics_seconds(env: PrimitiveEnv, data: mujoco.MjData, control_steps: int) -> float:
    """Seconds of plain mj_step on `data` (a copy) for as many substeps as `control_steps` take."""
    model = env.sim_env.sim.model._model
    substeps = control_steps * int(round(env.sim_env.control_timestep / env.sim_env.model_timestep))
    start = time.perf_counter()
    for _ in range(substeps):
        mujoco.mj_step(model, data)
    return time.perf_counter() - start


def time_paths(
    envs: dict[str, PrimitiveEnv], actions: list[tuple[int, np.ndarray]], seed: int
) -> dict[str, dict]:
    """Run `actions` on every env, alternating primitive by primitive so that the machine's load falls
    on all paths alike (resetting at the horizon with derived seeds); also time raw mj_step for the
    same substeps from the fast env's states (the physics floor)."""
    seconds = dict.fromkeys((*envs, "physics"), 0.0)
    steps = dict.fromkeys(envs, 0)
    episodes = dict.fromkeys(envs, 0)
    for env in envs.values():
        env.reset(seed=seed)
    fast = envs["fast"]
    for action in actions:
        before = copy.copy(fast.sim_env.sim.data._data)
        for path, env in envs.items():
            start = time.perf_counter()
            _, _, _, truncated, info = env.step(action)
            seconds[path] += time.perf_counter() - start
            steps[path] += info["low_level_steps"]
            if path == "fast":
                seconds["physics"] += physics_seconds(fast, before, info["low_level_steps"])
            if truncated:
                episodes[path] += 1
                env.reset(seed=seed + episodes[path])
    steps["physics"] = steps["fast"]
    return {
        path: {
            "steps_per_s": steps[path] / seconds[path],
            "primitives_per_s": len(actions) / seconds[path],
            "low_level_steps": steps[path],
        }
        for path in seconds
    }


def run_sim_bench(args: argparse.Namespace) -> dict:
    """Fast and reference paths on the same task and primitive sequence in one process, after warm-up."""
    if args.primitives < 1:
        raise UserError(f"--primitives must be at least 1, got {args.primitives}")
    envs = {path: maple_rl.make(args.task, sim_path=path) for path in PATHS}
    try:
        time_paths(envs, random_actions(envs["fast"], WARMUP_PRIMITIVES, args.seed + 1), args.seed + 1)
        results = time_paths(envs, random_actions(envs["fast"], args.primitives, args.seed), args.seed)
    finally:
        for env in envs.values():
            env.close()
    fast, reference, physics = results["fast"], results["robosuite"], results["physics"]
    return {
        "task": args.task,
        "primitives": args.primitives,
        "fast": fast,
        "reference": reference,
        # Plain mj_step for the fast path's substeps from its states: what physics alone allows.
        "physics_only": {"steps_per_s": physics["steps_per_s"]},
        "speedup": fast["steps_per_s"] / reference["steps_per_s"],
        "fast_share_of_physics_floor": fast["steps_per_s"] / physics["steps_per_s"],
        # The speedup a fast path with no cost besides mj_step would reach: the ceiling of `speedup`.
        "physics_floor_speedup": physics["steps_per_s"] / reference["steps_per_s"],
        "control_freq_hz": 10,
        **cpu_info(),
    }
