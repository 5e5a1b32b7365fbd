"""Where a trained policy's primitive aims when the episode must open with it.

    python examples/first_primitive_aim.py RUN_DIR --primitive grasp --episodes 40 --seed 1000

For each reset the policy's deterministic parameters for PRIMITIVE (tanh of its head's mean, on the
observation the policy sees, the prior's input included) run as the episode's first primitive.
Printed: how far the primitive's target lies from the task's nearest keypoint for it, across the
table and in height, its affordance score, and how often each stage succeeded right after it. The
Stack page (docs/results/stack_prior_comparison/README.md) uses it to compare the arms' grasps.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

import maple_rl
from maple_rl.training.collector import Collector, build_prior
from maple_rl.training.setup import build_env, read_run_config


def main(argv: list[str] | None = None) -> dict:
    """Run the episodes' first primitives; print the summary and return it with each episode's numbers."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--primitive", default="grasp")
    parser.add_argument("--episodes", type=int, default=40)
    parser.add_argument("--seed", type=int, default=1000)
    args = parser.parse_args(argv)

    cfg = read_run_config(args.run_dir)
    agent = maple_rl.load_agent(args.run_dir)
    env = build_env(cfg)
    names = list(env.primitive_names)
    if args.primitive not in names:
        parser.error(f"--primitive must be one of {', '.join(names)}")
    k = names.index(args.primitive)
    collector = Collector(
        env, agent, np.random.default_rng(args.seed), build_prior(cfg.prior, names), cfg.prior
    )

    offsets, scores, stages = [], [], []
    for seed in range(args.seed, args.seed + args.episodes):
        obs, _ = env.reset(seed=seed)
        agent_obs = torch.as_tensor(collector.agent_obs(obs, 0))[None]
        with torch.no_grad():
            mean = agent.param_policy.act_outputs(agent_obs, member=k)[0, : agent.param_dim]
        keypoints = env.task.keypoints(env.sim_env).get(args.primitive)
        keypoints = [np.array(point) for point in keypoints] if keypoints else []
        _, _, _, _, info = env.step((k, torch.tanh(mean).numpy()))
        scores.append(info["affordance"])
        stages.append(env.task.stage_success(env.sim_env))
        if keypoints:
            target = env.primitives[k].affordance_point()
            offsets.append(target - min(keypoints, key=lambda point: np.linalg.norm(target - point)))

    print(
        f"{args.run_dir} (epoch {agent.epoch}): {args.primitive} first, "
        f"{args.episodes} episodes from seed {args.seed}"
    )
    if offsets:
        across, height = np.linalg.norm(np.array(offsets)[:, :2], axis=1), np.array(offsets)[:, 2]
        print(
            f"  target to the nearest keypoint: across median {100 * np.median(across):.1f} cm "
            f"({np.mean(across < 0.02):.0%} within 2 cm); height above it median "
            f"{100 * np.median(height):.1f} cm (from {100 * min(height):.1f} to {100 * max(height):.1f})"
        )
    print(f"  affordance score mean {np.mean(scores):.2f}")
    stage_rates = {stage: float(np.mean([s[stage] for s in stages])) for stage in stages[0]}
    for stage, rate in stage_rates.items():
        print(f"  stage {stage} right after it: {rate:.0%}")
    return {
        "episodes": len(scores),
        "offsets": [offset.tolist() for offset in offsets],
        "affordance": scores,
        "stages": stage_rates,
    }


if __name__ == "__main__":
    main()
