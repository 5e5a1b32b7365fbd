"""Stable-Baselines3's SAC on Lift through MAPLE's flat action layout (one Box: one-hot, parameters).

    python examples/sb3_sac_lift.py --steps 20000

One SAC step is one primitive. `flat_action=True` wraps the env in `maple_rl.FlatActionWrapper`.
"""

from __future__ import annotations

import argparse

import gymnasium as gym
from stable_baselines3 import SAC
from stable_baselines3.common.env_checker import check_env

import maple_rl  # noqa: F401  (registers the maple_rl/<Task>-v0 ids)


def main(argv: list[str] | None = None) -> dict:
    """Train SAC for --steps primitives, save it, then run one deterministic episode."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--steps", type=int, default=20_000, help="primitives to train for")
    parser.add_argument("--learning-starts", type=int, default=1_000, help="random primitives first")
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--horizon", type=int, default=None, help="episode length in control steps")
    parser.add_argument("--out", default="sac_lift.zip", help="where to save the model")
    args = parser.parse_args(argv)

    options = {} if args.horizon is None else {"horizon": args.horizon}
    env = gym.make("maple_rl/Lift-v0", flat_action=True, **options)
    check_env(env, warn=False)  # Stable-Baselines3's own checker
    model = SAC("MlpPolicy", env, learning_starts=args.learning_starts, batch_size=args.batch_size, seed=0)
    model.learn(total_timesteps=args.steps)
    model.save(args.out)

    obs, _ = env.reset(seed=1_000)
    done, primitives, info = False, 0, {}
    while not done:
        action, _ = model.predict(obs, deterministic=True)
        obs, _, terminated, truncated, info = env.step(action)
        done, primitives = terminated or truncated or info["success"], primitives + 1
    env.close()
    result = {"model": args.out, "success": bool(info["success"]), "primitives": primitives}
    print(result)
    return result


if __name__ == "__main__":
    main()
