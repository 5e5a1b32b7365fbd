"""The `maple-rl` command: builds the parser from the SUBCOMMANDS modules and runs the chosen one."""

from __future__ import annotations

import argparse
import importlib
import importlib.metadata
import os
import sys

from maple_rl.errors import UserError

DESCRIPTION = """\
maple-rl trains MAPLE agents on robosuite 1.5 manipulation tasks: hybrid SAC over parameterized
behaviour primitives (a task policy picks a primitive such as reach, grasp or push, a parameter
policy its arguments, e.g. where to grasp), optionally guided by a human-given primitive sequence,
typed or recognised from hand gestures. It also evaluates trained runs, runs multi-seed sweeps and
reports on them, renders task scenes and records demonstrations.
"""

EPILOG = """\
`maple-rl COMMAND --help` lists a command's options. Bad input (an unknown task, preset or config
field, a malformed file) prints one line, `maple-rl: error: ...`, and exits with status 2.
"""

# Each module defines `register(subparsers)`, which adds its parser and sets `func(args) -> int`;
# --help lists them in this order.
SUBCOMMANDS = [
    "maple_rl.cli.train",
    "maple_rl.cli.eval",
    "maple_rl.cli.export",
    "maple_rl.cli.sweep",
    "maple_rl.cli.report",
    "maple_rl.cli.solve",
    "maple_rl.cli.render",
    "maple_rl.cli.demos",
    "maple_rl.cli.gestures",
    "maple_rl.cli.bench",
]


# Debian's libtcmalloc-minimal4, preloaded because the learner's updates run faster on it than on
# glibc malloc (docs/performance.md#threads-and-the-allocator).
TCMALLOC = "libtcmalloc_minimal.so.4"
LIBRARY_DIRS = ("/usr/lib/x86_64-linux-gnu", "/usr/lib/aarch64-linux-gnu", "/usr/lib64", "/usr/lib")


def package_version() -> str:
    """The version of the installed maple-rl package (its metadata)."""
    try:
        return importlib.metadata.version("maple-rl")
    except importlib.metadata.PackageNotFoundError:
        return "unknown (not installed)"


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    parser = argparse.ArgumentParser(
        prog="maple-rl",
        description=DESCRIPTION,
        epilog=EPILOG,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument("--version", action="version", version=f"%(prog)s {package_version()}")
    subparsers = parser.add_subparsers(dest="command", required=True, metavar="COMMAND", title="commands")
    for name in SUBCOMMANDS:
        importlib.import_module(name).register(subparsers)
    return parser


def preload_tcmalloc() -> None:
    """Re-run this command with tcmalloc preloaded where it is installed; MAPLE_RL_TCMALLOC=0 opts out.

    An allocator can only be chosen before the process starts, hence the exec. Child processes (the
    pipelined collector, sweep workers) inherit LD_PRELOAD.
    """
    preloaded = os.environ.get("LD_PRELOAD", "")
    if os.environ.get("MAPLE_RL_TCMALLOC", "1") == "0" or "tcmalloc" in preloaded:
        return
    paths = [os.path.join(directory, TCMALLOC) for directory in LIBRARY_DIRS]
    path = next((path for path in paths if os.path.exists(path)), None)
    if path is not None:
        env = {**os.environ, "LD_PRELOAD": f"{path} {preloaded}".strip()}
        os.execve(sys.executable, sys.orig_argv, env)  # the same command line, interpreter options included


def main(argv: list[str] | None = None) -> int:
    """Run the CLI (on the command line: with tcmalloc, see preload_tcmalloc); return the exit status."""
    if argv is None:
        preload_tcmalloc()
    parser = build_parser()
    args, extra = parser.parse_known_args(argv)
    if extra and not getattr(args, "accepts_extra", False):
        parser.error(f"unrecognized arguments: {' '.join(extra)}")
    args.extra = extra
    try:
        return int(args.func(args) or 0)
    except UserError as err:  # bad input; anything else is a bug and keeps its traceback
        message = " ".join(str(err).splitlines())
        print(f"maple-rl: error: {message}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    sys.exit(main())
