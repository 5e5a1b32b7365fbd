"""Where a trained policy's primitive aims: its targets against the task's keypoints.

    python examples/primitive_aim.py RUN_DIR --primitive reach --episodes 20 --seed 1000
    python examples/primitive_aim.py RUN_DIR --primitive grasp --first --episodes 40 --seed 1000

By default the deterministic policy plays the episodes that `maple-rl eval RUN_DIR --episodes N
--seed S` plays, and each time it chooses PRIMITIVE the choice is measured: how far the primitive's
target lies from the task's nearest keypoint for it, across the table and in height, and its
affordance score; each episode's first choice is also summarised by whether the episode was solved
in the end. With --first, each reset instead opens with
PRIMITIVE at the policy's deterministic parameters (tanh of its head's mean, on the observation the
policy sees, the prior's input included), and the stages that succeed right after it are counted.
The Stack page (docs/results/stack_prior_comparison/README.md) uses it for the arms' grasps and the
prior arm's placing reach.
"""

from __future__ import annotations

import argparse
from pathlib import Path

import numpy as np
import torch

import maple_rl
from maple_rl.training.collector import Collector, build_prior
from maple_rl.training.setup import build_env, read_run_config


def nearest_offset(target: np.ndarray | None, keypoints: list | None) -> np.ndarray | None:
    """The target minus the nearest keypoint (None without a target or keypoints)."""
    if not keypoints or target is None:
        return None
    return min((target - np.asarray(point) for point in keypoints), key=np.linalg.norm)


def policy_episodes(env, collector: Collector, k: int, primitive: str, episodes: int, seed: int) -> dict:
    """Play the deterministic policy as `maple-rl eval` does; measure every choice of primitive k."""
    rng = np.random.default_rng(seed)  # the episode seeds `maple-rl eval --seed` draws
    offsets, scores, solved, firsts, sequences = [], [], [], [], []
    for _ in range(episodes):
        obs, _ = env.reset(seed=int(rng.integers(2**31)))
        measured, sequence, success, t, done = 0, [], False, 0, False
        while not done:
            choice, x, _ = collector.agent.act(collector.agent_obs(obs, t), deterministic=True)
            keypoints = env.task.keypoints(env.sim_env).get(primitive)  # before the objects move
            obs, _, terminated, truncated, info = env.step((choice, x))
            t, done = t + 1, terminated or truncated
            if info["cut"]:  # cut off by the horizon: not part of the episode, as in evaluation
                continue
            sequence.append(info["primitive"])
            success = success or bool(info["success"])
            if choice == k:
                scores.append(info["affordance"])
                offset = nearest_offset(env.primitives[k].affordance_point(), keypoints)
                if offset is not None:
                    offsets.append(offset)
                    firsts.append(measured == 0)
                    measured += 1
        solved.extend([success] * measured)
        sequences.append(sequence)
    return {
        "offsets": offsets,
        "affordance": scores,
        "solved": solved,
        "first_in_episode": firsts,
        "sequences": sequences,
    }


def first_primitive(env, collector: Collector, k: int, primitive: str, episodes: int, seed: int) -> dict:
    """Open each reset (seeds seed, seed + 1, ...) with primitive k at deterministic parameters."""
    agent = collector.agent
    offsets, scores, stages = [], [], []
    for episode_seed in range(seed, seed + episodes):
        obs, _ = env.reset(seed=episode_seed)
        agent_obs = torch.as_tensor(collector.agent_obs(obs, 0))[None]
        with torch.no_grad():
            mean = agent.param_policy.act_outputs(agent_obs, member=k)[0, : agent.param_dim]
        keypoints = env.task.keypoints(env.sim_env).get(primitive)
        _, _, _, _, info = env.step((k, torch.tanh(mean).numpy()))
        scores.append(info["affordance"])
        stages.append(env.task.stage_success(env.sim_env))
        offset = nearest_offset(env.primitives[k].affordance_point(), keypoints)
        if offset is not None:
            offsets.append(offset)
    rates = {stage: float(np.mean([s[stage] for s in stages])) for stage in stages[0]}
    return {"offsets": offsets, "affordance": scores, "stages": rates}


def describe(offsets: list[np.ndarray]) -> str:
    """Median distance across the table and height above the keypoint, in cm."""
    across, height = np.linalg.norm(np.array(offsets)[:, :2], axis=1), np.array(offsets)[:, 2]
    return (
        f"across median {100 * np.median(across):.1f} cm ({np.mean(across < 0.02):.0%} within 2 cm, "
        f"{np.mean(across < 0.03):.0%} within 3 cm); height above it median {100 * np.median(height):.1f} cm "
        f"(from {100 * min(height):.1f} to {100 * max(height):.1f})"
    )


def main(argv: list[str] | None = None) -> dict:
    """Measure the primitive's targets; print the summary and return it with each measurement."""
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("run_dir", type=Path)
    parser.add_argument("--primitive", default="grasp")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=1000)
    parser.add_argument("--first", action="store_true", help="open each episode with the primitive")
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
    measure = first_primitive if args.first else policy_episodes
    result = measure(env, collector, k, args.primitive, args.episodes, args.seed)

    opening = f"{args.primitive} first" if args.first else f"the policy's choices of {args.primitive}"
    print(f"{args.run_dir} (epoch {agent.epoch}): {opening}, {args.episodes} episodes from seed {args.seed}")
    offsets = result["offsets"]
    scores = result["affordance"]
    print(
        f"  {len(scores)} measured; affordance score mean {np.mean(scores) if scores else float('nan'):.2f}"
    )
    if offsets:
        print(f"  target to the nearest keypoint: {describe(offsets)}")
    for outcome in (True, False) if "solved" in result else ():
        group = [
            offset
            for offset, solved, first in zip(
                offsets, result["solved"], result["first_in_episode"], strict=True
            )
            if first and solved == outcome
        ]
        if group:
            label = "solved" if outcome else "unsolved"
            print(f"  first choice in each {label} episode ({len(group)}): {describe(group)}")
    for stage, rate in result.get("stages", {}).items():
        print(f"  stage {stage} right after it: {rate:.0%}")
    return {"episodes": args.episodes, **result, "offsets": [offset.tolist() for offset in offsets]}


if __name__ == "__main__":
    main()
