"""`maple-rl bench vec`: primitives/s of one env against `--envs` async envs (`gymnasium.make_vec`)."""

from __future__ import annotations

import argparse
import os
import platform
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

import maple_rl
from maple_rl.errors import UserError
from maple_rl.sim.registry import GYM_IDS

WARMUP_STEPS = 3  # per env: numba's cached kernels load and robosuite compiles on first use


def cpu_model() -> str:
    """The CPU's model name (from /proc/cpuinfo where there is one)."""
    cpuinfo = Path("/proc/cpuinfo")
    if cpuinfo.is_file():
        for line in cpuinfo.read_text().splitlines():
            if line.startswith("model name"):
                return line.split(":", 1)[1].strip()
    return platform.processor() or "unknown"


def time_vector_env(envs: gym.vector.VectorEnv, steps: int, rng: np.random.Generator) -> tuple[int, float]:
    """Primitives executed and seconds taken by `steps` vector steps of random primitives.

    A sub-env whose episode ended resets on its next step (gymnasium's next-step autoreset) instead of
    executing a primitive; those steps are not counted.
    """
    space = envs.single_action_space
    num_envs, primitives, seconds = envs.num_envs, 0, 0.0
    resetting = np.zeros(num_envs, bool)
    for _ in range(steps):
        action = (rng.integers(space[0].n, size=num_envs), rng.uniform(-1, 1, (num_envs, space[1].shape[0])))
        start = time.perf_counter()
        _, _, terminated, truncated, _ = envs.step(action)
        seconds += time.perf_counter() - start
        primitives += int((~resetting).sum())
        resetting = terminated | truncated
    return primitives, seconds


def run_vec_bench(args: argparse.Namespace) -> dict:
    """The same number of random primitives on one in-process env and on `args.envs` async sub-envs."""
    if args.envs < 2:
        raise UserError(f"--envs must be at least 2 (the baseline is one env), got {args.envs}")
    if args.primitives < args.envs:
        raise UserError(f"--primitives must be at least --envs ({args.envs}), got {args.primitives}")
    gym_id = {task: gym_id for gym_id, task in GYM_IDS.items()}.get(args.task)
    if gym_id is None:
        raise UserError(f"task {args.task!r} has no gymnasium id; valid: {', '.join(GYM_IDS.values())}")
    results = {}
    for name, num_envs, mode in (("single", 1, "sync"), ("async", args.envs, "async")):
        envs = gym.make_vec(gym_id, num_envs=num_envs, vectorization_mode=mode)
        try:
            envs.reset(seed=args.seed)
            time_vector_env(envs, WARMUP_STEPS, np.random.default_rng(args.seed + 1))
            primitives, seconds = time_vector_env(
                envs, args.primitives // num_envs, np.random.default_rng(args.seed)
            )
        finally:
            envs.close()
        results[name] = {"envs": num_envs, "primitives": primitives, "primitives_per_s": primitives / seconds}
    return {
        "task": args.task,
        "single": results["single"],
        "async": results["async"],
        "speedup": results["async"]["primitives_per_s"] / results["single"]["primitives_per_s"],
        "cpu": cpu_model(),
        "cpu_count": os.cpu_count(),
        "maple_rl": maple_rl.__version__,
    }
