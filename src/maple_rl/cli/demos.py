"""`maple-rl demos TASK --out FILE.hdf5`: scripted-plan (or policy) demonstrations in robomimic's layout."""

from __future__ import annotations

import argparse
import json

from maple_rl.experiments.demos import LEVELS, record_demos


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `demos` subcommand."""
    parser = subparsers.add_parser("demos", help="write demonstrations (robomimic's HDF5 layout)")
    parser.add_argument("task", help="task name, e.g. lift")
    parser.add_argument("--out", required=True, help="the HDF5 file to write")
    parser.add_argument("--episodes", type=int, default=10, help="demos to write")
    parser.add_argument(
        "--level", default="primitive", choices=LEVELS, help="a row per primitive or per step"
    )
    parser.add_argument("--clutter", default="none", help="none, low or high")
    parser.add_argument(
        "--noise", type=float, default=0.0, help="std of Gaussian noise on the plan's parameters"
    )
    parser.add_argument(
        "--policy", default=None, metavar="RUN", help="roll out a trained run instead of the plan"
    )
    parser.add_argument("--seed", type=int, default=0, help="first reset seed")
    parser.add_argument("--keep-failures", action="store_true", help="also write unsuccessful episodes")
    parser.add_argument("--json", action="store_true", help="print one JSON object")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Record the demos and print the summary."""
    result = record_demos(
        args.task,
        args.episodes,
        args.out,
        level=args.level,
        clutter=args.clutter,
        noise=args.noise,
        policy=args.policy,
        seed=args.seed,
        keep_failures=args.keep_failures,
    )
    if args.json:
        print(json.dumps(result))
    else:
        print(
            f"{result['out']}: {result['demos']} of {result['requested']} demos ({result['successes']} "
            f"successful, {result['attempts']} tried), {result['samples']} {args.level}-level rows"
        )
    return 0 if result["demos"] == result["requested"] else 1
