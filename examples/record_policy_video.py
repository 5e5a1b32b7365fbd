"""Load a trained maple-rl run and record its deterministic policy on the run's task as an mp4.

    maple-rl train --task lift --preset maple --out runs/
    python examples/record_policy_video.py runs/<run> --out lift.mp4

One frame per 10 Hz control step (`env.control_step_hooks`), rendered with render_mode="rgb_array".
"""

from __future__ import annotations

import argparse

import imageio.v2 as imageio

import maple_rl
from maple_rl.training.setup import read_run_config


def main(argv: list[str] | None = None) -> dict:
    """Roll out --episodes deterministic episodes of RUN's agent and write the video."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("run", help="a run directory (with config.json and checkpoints/)")
    parser.add_argument("--out", default="policy.mp4")
    parser.add_argument("--episodes", type=int, default=1)
    parser.add_argument("--camera", default="frontview")
    parser.add_argument("--size", type=int, default=256, help="frame width and height in pixels")
    parser.add_argument("--max-primitives", type=int, default=None, help="cut episodes after this many")
    args = parser.parse_args(argv)

    env_config = read_run_config(args.run).env
    agent = maple_rl.load_agent(args.run)
    env = maple_rl.make(
        env_config.task,
        render_mode="rgb_array",
        camera=args.camera,
        image_size=args.size,
        **env_config.options(),
    )
    if agent.obs_dim != env.observation_space.shape[0]:
        raise SystemExit(f"{args.run} feeds its prior to the agent; this example plays runs without one")
    writer = imageio.get_writer(args.out, fps=10)
    env.control_step_hooks.append(lambda: writer.append_data(env.render()))
    successes = 0
    for episode in range(args.episodes):
        obs, _ = env.reset(seed=episode)
        writer.append_data(env.render())
        done, primitives, info = False, 0, {}
        while not done:
            index, params, _ = agent.act(obs, deterministic=True)
            obs, _, terminated, truncated, info = env.step((index, params))
            primitives += 1
            done = terminated or truncated or primitives == args.max_primitives
        successes += bool(info["success"])
    writer.close()
    env.close()
    result = {"video": args.out, "episodes": args.episodes, "successes": successes}
    print(result)
    return result


if __name__ == "__main__":
    main()
