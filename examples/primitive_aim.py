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


class ChoiceRecorder:
    """The env, recording each step that runs primitive k: its target's offset and affordance score."""

    def __init__(self, env, k: int, primitive: str) -> None:
        self.env, self.k, self.primitive = env, k, primitive
        self.episodes: list[list[tuple[np.ndarray | None, float]]] = []

    def __getattr__(self, name: str):
        return getattr(self.env, name)

    def reset(self, **kwargs):
        """Reset the env; a new episode's records begin."""
        self.episodes.append([])
        return self.env.reset(**kwargs)

    def step(self, action):
        """Step the env; record the step if it ran primitive k and the episode counts it."""
        keypoints = self.env.task.keypoints(self.env.sim_env).get(self.primitive)  # before objects move
        result = self.env.step(action)
        info = result[-1]
        if action[0] == self.k and not info["cut"]:  # a cut step is not part of the episode
            self.episodes[-1].append((nearest_offset(info["target"], keypoints), info["affordance"]))
        return result


def policy_episodes(collector: Collector, recorder: ChoiceRecorder, episodes: int) -> dict:
    """The episodes `maple-rl eval --seed` plays (a collector on the recorded env, seeded alike)."""
    stats = collector.collect_episodes(episodes, deterministic=True)
    offsets, scores, solved, firsts = [], [], [], []
    for episode, records in zip(stats, recorder.episodes, strict=True):
        measured = [offset for offset, _ in records if offset is not None]
        scores += [score for _, score in records]
        offsets += measured
        solved += [episode.success] * len(measured)
        firsts += [i == 0 for i in range(len(measured))]
    return {
        "offsets": offsets,
        "affordance": scores,
        "solved": solved,
        "first_in_episode": firsts,
        "sequences": [episode.primitives for episode in stats],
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
        stages.append(info["stage_success"])
        offset = nearest_offset(info["target"], keypoints)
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
    recorder = ChoiceRecorder(env, k, args.primitive)
    rng = np.random.default_rng(args.seed)  # as `maple-rl eval --seed` seeds its episodes
    collector = Collector(recorder, agent, rng, build_prior(cfg.prior, names), cfg.prior)
    if args.first:
        result = first_primitive(env, collector, k, args.primitive, args.episodes, args.seed)
    else:
        result = policy_episodes(collector, recorder, args.episodes)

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
