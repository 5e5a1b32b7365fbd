"""`maple-rl gestures eval|demo`: the hand-gesture classifier and gesture demonstrations of a sequence."""

from __future__ import annotations

import argparse
import json

from maple_rl.errors import UserError
from maple_rl.prior.gesture_mapping import DEFAULT_MIN_FRAMES
from maple_rl.prior.synthetic_demonstration import (
    DemoConfig,
    gesture_demo,
    reference_from_sequence,
    reference_from_task,
)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `gestures` subcommand with its `eval` and `demo` actions."""
    parser = subparsers.add_parser("gestures", help="gesture classifier and gesture demonstrations")
    actions = parser.add_subparsers(dest="action", required=True, metavar="ACTION")
    common = argparse.ArgumentParser(add_help=False)
    common.add_argument("--data", required=True, help="common_gestures.npz or the directory holding it")
    common.add_argument(
        "--model", help="saved classifier, trained if absent (default ~/.cache/maple-rl/gestures.pt)"
    )
    common.add_argument("--json", action="store_true", help="print only the JSON object")

    evaluate = actions.add_parser("eval", parents=[common], help="test accuracy and confusion matrix")
    evaluate.add_argument("--retrain", action="store_true", help="train even if a saved model exists")
    evaluate.add_argument("--out", default=".", help="directory for gesture_confusion.png")
    evaluate.set_defaults(func=run_eval)

    demo = actions.add_parser(
        "demo", parents=[common], help="act out a sequence with test gestures, recognise it"
    )
    source = demo.add_mutually_exclusive_group(required=True)
    source.add_argument("--task", help="use the task's reference sequence (its scripted plan)")
    source.add_argument("--sequence", help='a primitive sequence such as "grasp, reach, release"')
    demo.add_argument(
        "--noise", type=float, default=0.0, help="fraction of frames replaced by other gestures"
    )
    demo.add_argument("--seed", type=int, default=0)
    demo.add_argument("--frames-per-step", type=int, default=DemoConfig.frames_per_step)
    demo.add_argument(
        "--min-frames", type=int, default=DEFAULT_MIN_FRAMES, help="frames a gesture must be held"
    )
    demo.add_argument("--episodes", type=int, default=1, help="demonstrations (seeds) to score")
    demo.add_argument("--table", help="YAML/JSON gesture -> primitive table (overrides the defaults)")
    demo.add_argument("--save", help="write the first demonstration as a .npz gesture file")
    demo.set_defaults(func=run_demo)


def run_eval(args: argparse.Namespace) -> int:
    """Print test accuracy and per-class accuracy; save the confusion-matrix PNG."""
    from maple_rl.prior.gesture_evaluation import evaluate_gestures  # deferred: torch loads only when used

    result = evaluate_gestures(args.data, args.model, args.retrain, args.out)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"{'trained and saved' if result['trained'] else 'loaded'} model: {result['model']}")
    print(f"test accuracy: {result['accuracy']:.4f} ({result['test_samples']} samples)")
    for name, accuracy in result["per_class"].items():
        print(f"  {name:<9} {accuracy:.4f}")
    print(f"confusion matrix: {result['confusion_png']}")
    print("data: imitrob/teleop_gesture_toolbox (Apache-2.0)")
    return 0


def run_demo(args: argparse.Namespace) -> int:
    """Act out the reference sequence, recognise it and print the recognised sequence and edit distance."""
    if args.episodes < 1:
        raise UserError(f"--episodes must be >= 1, got {args.episodes}")
    reference = reference_from_task(args.task) if args.task else reference_from_sequence(args.sequence)
    config = DemoConfig(args.frames_per_step, args.noise, args.seed, args.episodes)
    result = gesture_demo(args.data, reference, config, args.model, args.table, args.min_frames, args.save)
    if args.json:
        print(json.dumps(result))
        return 0
    print(f"gestures:      {', '.join(result['gestures'])}")
    print(f"recognised:    {', '.join(result['recognised']) or '(nothing)'}")
    print(f"reference:     {', '.join(result['reference'])}")
    print(f"edit distance: {result['edit_distance']}")
    if args.episodes > 1:
        print(
            f"exact recovery over {args.episodes} seeds: {result['exact_recovery_rate']:.3f} "
            f"(mean edit distance {result['mean_edit_distance']:.3f}, noise {args.noise})"
        )
    if "saved" in result:
        print(f"saved demonstration: {result['saved']}")
    return 0
