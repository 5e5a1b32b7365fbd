"""How far above an object's centre a grasp may aim and still hold it: scripted grasps on the real scene.

    python examples/grasp_height.py --task stack --heights 0,0.5,1,1.5,2 --episodes 10 --seed 1000

For each height (cm above the grasp keypoint, the object's centre) and reset seed, one grasp at
the keypoint plus that height, yaw 0, runs as the episode's first primitive, and the task's grasp
stage says whether the object is held after it. The Stack page
(docs/results/stack_prior_comparison/README.md) compares the plain arm's grasp aims with this window.
"""

from __future__ import annotations

import argparse

import numpy as np

import maple_rl
from maple_rl.sim.tasks.base import PlanStep
from maple_rl.training.setup import build_env


def main(argv: list[str] | None = None) -> dict[float, float]:
    """Print and return the share of grasps that hold, per height in cm."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--task", default="stack")
    parser.add_argument("--heights", default="0,0.5,1,1.5,2", help="cm above the keypoint, comma-separated")
    parser.add_argument("--episodes", type=int, default=10)
    parser.add_argument("--seed", type=int, default=1000)
    args = parser.parse_args(argv)

    env = build_env(maple_rl.apply_overrides(maple_rl.load_preset("maple"), {"env.task": args.task}))
    env.reset(seed=args.seed)
    if "grasp" not in env.primitive_names or "grasp" not in env.task.stage_success(env.sim_env):
        parser.error(f"{args.task} has no grasp primitive or no grasp stage")
    held = {}
    for height in (float(text) for text in args.heights.split(",")):
        outcomes = []
        for seed in range(args.seed, args.seed + args.episodes):
            env.reset(seed=seed)
            keypoint = np.asarray(env.task.keypoints(env.sim_env)["grasp"][0])
            env.step(env.encode(PlanStep("grasp", pos=keypoint + [0.0, 0.0, height / 100.0])))
            outcomes.append(env.task.stage_success(env.sim_env)["grasp"])
        held[height] = float(np.mean(outcomes))
        print(f"{args.task}: {height:.1f} cm above the keypoint, held in {sum(outcomes)} of {len(outcomes)}")
    return held


if __name__ == "__main__":
    main()
