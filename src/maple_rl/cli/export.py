"""`maple-rl export RUN_DIR OUT_DIR`: a run directory cut to what acting needs (a shippable policy)."""

from __future__ import annotations

import argparse


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `export` subcommand."""
    parser = subparsers.add_parser("export", help="a trained run's policy alone, to ship or evaluate")
    parser.add_argument("run_dir", metavar="RUN_DIR")
    parser.add_argument(
        "out", metavar="OUT_DIR", help="the folder to write; `maple-rl eval OUT_DIR` accepts it"
    )
    parser.add_argument(
        "--checkpoint", metavar="PATH", help="checkpoint file (default checkpoints/latest.pt)"
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Export and print where the policy went and its size."""
    from maple_rl.training.evaluation import export_policy  # deferred: imports torch

    out = export_policy(args.run_dir, args.out, args.checkpoint)
    size = sum(path.stat().st_size for path in out.rglob("*") if path.is_file())
    print(f"wrote {out} ({size / 1e6:.2f} MB): maple-rl eval {out}")
    return 0
