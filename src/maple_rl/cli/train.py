"""`maple-rl train`: train MAPLE on a task from a preset, with any config field overridden."""

from __future__ import annotations

import argparse
import signal
import sys
import textwrap

from maple_rl.errors import UserError
from maple_rl.training.config import config_fields

EPILOG = """\
Any config field can be overridden, as `--FIELD VALUE`, `--FIELD=VALUE` or `--set FIELD=VALUE`,
with dotted names for nested fields, e.g. `--sac.gamma 0.95 --env.horizon 100 --set replay_size=1e5`.
{fields}
Presets and their values: docs/presets.md. Ctrl-C saves the last completed epoch; continue it with
--resume RUN_DIR (optionally with a larger --epochs).
"""


def fields_help() -> str:
    """The config fields, from the config dataclasses: top-level ones, then `section.* (...)` per section."""
    sections: dict[str, list[str]] = {}
    for name in config_fields():
        section, _, field = name.rpartition(".")
        sections.setdefault(section, []).append(field)
    top = sections.pop("")
    parts = [*top, *(f"{section}.* ({', '.join(fields)})" for section, fields in sections.items())]
    return textwrap.fill("Fields: " + ", ".join(parts) + ".", width=100, break_on_hyphens=False)


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `train` subcommand."""
    parser = subparsers.add_parser(
        "train",
        help="train MAPLE (hybrid SAC over primitives) on a task",
        epilog=EPILOG.format(fields=fields_help()),
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--task", help="task name (default: the preset's, lift)")
    parser.add_argument("--preset", default="maple", help="maple, thesis, thesis_prior or smoke")
    parser.add_argument("--seed", help="random seed (default 0)")
    parser.add_argument("--epochs", help="number of epochs (default: the preset's)")
    parser.add_argument("--out", default="runs/", help="folder for new run directories (default runs/)")
    parser.add_argument("--device", help="auto, cpu or cuda (default auto)")
    parser.add_argument("--resume", metavar="RUN_DIR", help="continue this run from its latest checkpoint")
    parser.add_argument(
        "--no-save-replay", action="store_true", help="leave the replay buffer out of checkpoints"
    )
    parser.add_argument(
        "--prior", metavar="SEQUENCE", help='prior primitive sequence, e.g. "grasp, reach, release"'
    )
    parser.add_argument("--prior-file", metavar="FILE", help="prior sequence from a YAML/JSON file")
    parser.add_argument("--prior-gestures", metavar="FILE", help="prior sequence from a gesture recording")
    parser.add_argument(
        "--set",
        action="append",
        default=[],
        metavar="FIELD=VALUE",
        help="override a config field (repeatable)",
    )
    parser.set_defaults(func=run, accepts_extra=True)


def overrides_from_args(args: argparse.Namespace) -> dict[str, str]:
    """The config overrides the command line asks for, explicit flags and `--FIELD VALUE` pairs."""
    overrides: dict[str, str] = {}
    flags = {
        "env.task": args.task,
        "seed": args.seed,
        "epochs": args.epochs,
        "device": args.device,
        "prior.sequence": args.prior,
        "prior.file": args.prior_file,
        "prior.gestures": args.prior_gestures,
    }
    overrides.update({field: value for field, value in flags.items() if value is not None})
    if args.no_save_replay:
        overrides["save_replay"] = "false"
    for item in args.set:
        field, sep, value = item.partition("=")
        if not sep:
            raise UserError(f"--set expects FIELD=VALUE, got {item!r}")
        overrides[field.strip()] = value
    overrides.update(_field_pairs(getattr(args, "extra", [])))
    return overrides


def _field_pairs(extra: list[str]) -> dict[str, str]:
    pairs: dict[str, str] = {}
    i = 0
    while i < len(extra):
        token = extra[i]
        if not token.startswith("--"):
            raise UserError(f"unexpected argument {token!r}; overrides look like --sac.gamma 0.95")
        field, sep, value = token[2:].partition("=")
        if not sep:
            if i + 1 >= len(extra):
                raise UserError(f"--{field} needs a value")
            value = extra[i + 1]
            i += 1
        pairs[field] = value
        i += 1
    return pairs


def _interrupt(signum: int, frame: object) -> None:
    raise KeyboardInterrupt


def run(args: argparse.Namespace) -> int:
    """Build the config and train; prints the run directory. SIGTERM (a scheduler's stop) acts as Ctrl-C."""
    previous = signal.signal(signal.SIGTERM, _interrupt)
    try:
        from maple_rl.training import apply_overrides, load_preset, train  # deferred: imports torch
        from maple_rl.training.setup import read_run_config

        overrides = overrides_from_args(args)
        if args.resume:
            cfg = apply_overrides(read_run_config(args.resume), overrides)
        else:
            cfg = apply_overrides(load_preset(args.preset), overrides)
        run_dir = train(cfg, out=args.out, resume=args.resume)
    except KeyboardInterrupt:
        # Once training started, the trainer has saved the last completed epoch and said where.
        print("maple-rl train: interrupted", file=sys.stderr)
        return 130
    finally:
        signal.signal(signal.SIGTERM, previous)  # `main([...])` called in-process leaves no handler behind
    print(f"run directory: {run_dir}")
    return 0
