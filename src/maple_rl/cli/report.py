"""`maple-rl report`: Markdown tables and PNG figures from sweep and run directories."""

from __future__ import annotations

import argparse

from maple_rl.experiments.report import build_report, parse_epochs


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `report` subcommand."""
    parser = subparsers.add_parser("report", help="tables and figures of sweeps/runs as report.md")
    parser.add_argument("dirs", nargs="+", metavar="SWEEP_OR_RUN_DIR")
    parser.add_argument("--out", required=True, help="directory for report.md and its figures")
    parser.add_argument("--epochs", help="epochs of the primitive-sequence charts, e.g. 100,2000")
    parser.add_argument("--reference", help='reference primitive sequence, e.g. "grasp, reach, release"')
    parser.add_argument("--final-window", type=int, default=1, help="average the last N evaluations per seed")
    parser.add_argument(
        "--until",
        type=int,
        metavar="EPOCH",
        help="use runs only up to this epoch (to compare runs of different lengths)",
    )
    parser.add_argument(
        "--threshold",
        type=float,
        default=90.0,
        metavar="PERCENT",
        help="success rate of the epochs-to-success table (default 90)",
    )
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Build the report and print where it is."""
    report = build_report(
        args.dirs,
        args.out,
        epochs=parse_epochs(args.epochs),
        reference=args.reference,
        final_window=args.final_window,
        until=args.until,
        threshold=args.threshold,
    )
    print(
        f"wrote {report.path} ({len(report.figures)} figures, {sum(len(g.runs) for g in report.groups)} runs)"
    )
    return 0
