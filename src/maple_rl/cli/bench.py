"""`maple-rl bench sim|learner|epoch|vec`: speed and memory numbers, each against a same-run baseline."""

from __future__ import annotations

import argparse
import importlib
import json

# bench name -> (module, function); each function takes the parsed args and returns a JSON-able dict.
BENCHES = {
    "sim": ("maple_rl.bench.sim", "run_sim_bench"),
    "learner": ("maple_rl.bench.learner", "run_learner_bench"),
    "epoch": ("maple_rl.bench.epoch", "run_epoch_bench"),
    "vec": ("maple_rl.bench.vec", "run_vec_bench"),
}


def register(subparsers: argparse._SubParsersAction) -> None:
    """Add the `bench` subcommand."""
    parser = subparsers.add_parser("bench", help="speed/memory benchmarks against a same-run baseline")
    parser.add_argument("which", choices=sorted(BENCHES))
    parser.add_argument("--task", default="lift")
    parser.add_argument("--device", default="cpu", help="cpu, cuda or auto (learner bench)")
    parser.add_argument("--precision", default="auto", choices=["auto", "bf16", "fp32"])
    parser.add_argument("--primitives", type=int, default=60, help="primitives per path (sim, vec bench)")
    parser.add_argument("--envs", type=int, default=2, help="async sub-envs against one env (vec bench)")
    parser.add_argument("--updates", type=int, default=50, help="updates per variant (learner bench)")
    parser.add_argument(
        "--threads", type=int, default=1, help="torch threads of both learners (learner bench; 0: auto)"
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--scale", type=float, default=1.0, help="budget multiplier in (0, 1] (epoch bench)")
    parser.add_argument("--json", action="store_true", help="print only the JSON object")
    parser.set_defaults(func=run)


def run(args: argparse.Namespace) -> int:
    """Run the chosen benchmark and print its numbers."""
    module, function = BENCHES[args.which]
    result = getattr(importlib.import_module(module), function)(args)
    print(json.dumps(result) if args.json else json.dumps(result, indent=2))
    return 0
