"""`maple-rl eval RUN_DIR`: deterministic episodes of a trained run, with each episode's primitives."""

from __future__ import annotations

import argparse
import json

from maple_rl.errors import UserError


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `eval` subcommand."""
    parser = subparsers.add_parser("eval", help="evaluate a trained run's policy (deterministic)")
    parser.add_argument("run_dir", metavar="RUN_DIR")
    parser.add_argument(
        "--checkpoint", metavar="PATH", help="checkpoint file (default checkpoints/latest.pt)"
    )
    parser.add_argument("--episodes", type=int, default=50, help="episodes per evaluation (default 50)")
    parser.add_argument("--seed", type=int, default=0, help="seed of the episodes' resets (default 0)")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or auto (default cpu)")
    parser.add_argument(
        "--clutter",
        metavar="LEVEL",
        help="evaluate under clutter none, low or high, --runs times (writes evaluations/clutter_LEVEL.json)",
    )
    parser.add_argument("--runs", type=int, default=5, help="evaluations with --clutter (default 5)")
    parser.add_argument("--video", metavar="FILE.mp4", help="record --episodes rollouts to this mp4")
    parser.add_argument(
        "--trace",
        action="store_true",
        help="also give each primitive's target, reward, affordance and stage rewards",
    )
    parser.add_argument("--json", action="store_true", help="print the result as JSON")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Evaluate and print success rate, mean return and the primitive sequences."""
    from maple_rl.training import evaluate_clutter, evaluate_run  # deferred: imports torch
    from maple_rl.training.evaluation import record_video

    if args.trace and (args.video is not None or args.clutter is not None):
        raise UserError("--trace traces a plain evaluation: leave out --video and --clutter")
    if args.video is not None:
        result = record_video(args.run_dir, args.video, args.episodes, args.checkpoint, seed=args.seed)
        if args.json:
            print(json.dumps(result))
        else:
            print(f"wrote {result['video']}: {result['frames']} frames, success {result['success_rate']:.3f}")
        return 0

    if args.clutter is not None:
        summary = evaluate_clutter(
            args.run_dir, args.clutter, args.runs, args.episodes, args.checkpoint, args.seed
        )
        if args.json:
            print(json.dumps(summary))
        else:
            print(f"clutter {summary['clutter']}: success {summary['mean']:.3f} +- {summary['std']:.3f}")
        return 0
    result = evaluate_run(
        args.run_dir, args.checkpoint, args.episodes, seed=args.seed, device=args.device, trace=args.trace
    )
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{result['checkpoint']} (epoch {result['epoch']}), {result['num_episodes']} episodes")
    print(f"success rate {result['success_rate']:.3f}, mean return {result['mean_return']:.3f}")
    for i, episode in enumerate(result["episodes"]):
        mark = "success" if episode["success"] else "fail"
        print(f"{i:3d} {mark:7s} {episode['return']:9.3f}  {' '.join(episode['primitives'])}")
        for step in episode.get("steps", []):
            print(f"      {_trace_line(step)}")
    return 0


def _trace_line(step: dict) -> str:
    """One traced primitive: name, target, reward, affordance and stage rewards."""
    target = "-" if step["target"] is None else "(" + ", ".join(f"{v:.3f}" for v in step["target"]) + ")"
    stages = " ".join(f"{name} {value:.2f}" for name, value in step["stage_rewards"].items())
    return (
        f"{step['primitive']:8s} target {target:24s} reward {step['reward']:8.3f} "
        f"affordance {step['affordance']:.2f}  {stages}"
    )
    return 0
