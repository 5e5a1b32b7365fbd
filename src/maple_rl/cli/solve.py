"""`maple-rl solve TASK`: run the task's scripted primitive plan and report its success rate."""

from __future__ import annotations

import argparse
import json

import maple_rl
from maple_rl.errors import UserError
from maple_rl.sim.scripted import solve


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `solve` subcommand."""
    parser = subparsers.add_parser("solve", help="run a task's scripted plan (a sanity check of the env)")
    parser.add_argument("task", help="task name, e.g. lift")
    parser.add_argument("--episodes", type=int, default=20)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--clutter", default="none", help="none, low or high")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the plan and print the summary."""
    if args.episodes < 1:
        raise UserError("--episodes must be at least 1")
    env = maple_rl.make(args.task, clutter=args.clutter)
    result = solve(env, args.episodes, args.seed)
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['task']}: success {result['success_rate']:.0%} over {args.episodes} episodes, "
            f"{result['mean_primitives']:.1f} primitives, plan {' -> '.join(result['plan'])}"
        )
    return 0
