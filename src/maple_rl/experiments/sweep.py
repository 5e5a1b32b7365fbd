"""Sweeps: the cartesian product tasks x grid values x seeds, one run directory each, tracked in a manifest.

Re-running a sweep skips runs whose state is `done` and resumes the others from their latest
checkpoint (through the trainer's `resume`), so an interrupted sweep is continued by running the
same command again.
"""

from __future__ import annotations

import itertools
import os
import re
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path

from maple_rl.errors import UserError
from maple_rl.experiments.local_backend import run_locally
from maple_rl.experiments.manifest import Manifest, RunEntry, manifest_path, read_manifest, write_manifest
from maple_rl.experiments.ray_backend import run_with_ray
from maple_rl.experiments.runner import RunFn, train_run

TASK_FIELD = "env.task"
SEED_FIELD = "seed"
BACKENDS = ("local", "ray")


@dataclass
class SweepSpec:
    """What to run: tasks, grid fields and their values, the seed count, a preset and fixed overrides."""

    tasks: list[str]
    grid: dict[str, list[str]] = field(default_factory=dict)
    seeds: int = 1
    preset: str = "maple"
    fixed: dict[str, str] = field(default_factory=dict)


def parse_assignment(text: str) -> tuple[str, str]:
    """Split `field=value` (the form of --set and --grid arguments)."""
    name, sep, value = text.partition("=")
    if not sep or not name.strip() or not value.strip():
        raise UserError(f"expected field=value, got {text!r} (e.g. sac.hidden_size=256)")
    return name.strip(), value.strip()


def parse_grid(items: Sequence[str]) -> dict[str, list[str]]:
    """Parse --grid arguments like `sac.hidden_size=32,64,128` into {field: [values]}."""
    grid: dict[str, list[str]] = {}
    for item in items:
        name, values = parse_assignment(item)
        if name in (TASK_FIELD, SEED_FIELD):
            raise UserError(f"do not put {name} in --grid; use --tasks and --seeds")
        if name in grid:
            raise UserError(f"--grid field {name} given twice; list all its values once: {name}=a,b,c")
        grid[name] = [value.strip() for value in values.split(",") if value.strip()]
    return grid


def run_name(task: str, grid_values: dict[str, str], seed: int) -> str:
    """Readable directory name, e.g. `lift__sac.hidden_size=64__s0`."""
    parts = [task, *(f"{name}={value}" for name, value in grid_values.items()), f"s{seed}"]
    # Path separators and spaces would make odd directories; keep names one path component.
    return "__".join(re.sub(r"[\s/\\]+", "-", part) for part in parts)


def expand_sweep(spec: SweepSpec) -> list[RunEntry]:
    """All runs of the sweep, tasks outermost and seeds innermost."""
    if not spec.tasks:
        raise UserError("a sweep needs at least one task (--tasks lift stack ...)")
    if spec.seeds < 1:
        raise UserError(f"--seeds must be at least 1, got {spec.seeds}")
    for name in spec.fixed:
        if name in spec.grid or name in (TASK_FIELD, SEED_FIELD):
            raise UserError(f"--set {name} conflicts with the swept fields; set it in one place only")
    names = list(spec.grid)
    runs = []
    for task in spec.tasks:
        for values in itertools.product(*(spec.grid[name] for name in names)):
            grid_values = dict(zip(names, values, strict=True))
            for seed in range(spec.seeds):
                overrides = {**spec.fixed, TASK_FIELD: task, **grid_values, SEED_FIELD: str(seed)}
                name = run_name(task, grid_values, seed)
                runs.append(RunEntry(name=name, overrides=overrides, dir=name))
    return runs


def check_run_configs(preset: str, runs: Sequence[RunEntry]) -> None:
    """Build every run's config from the preset and its overrides: a bad field or value is refused
    here, before any run starts, naming the run."""
    from maple_rl.training.config import apply_overrides, load_preset  # deferred: imports torch

    for run in runs:
        try:
            apply_overrides(load_preset(preset), run.overrides)
        except UserError as err:
            raise UserError(f"run {run.name}: {err}") from None


def prepare_manifest(sweep_dir: Path, spec: SweepSpec) -> tuple[Manifest, list[RunEntry]]:
    """Create or extend the sweep's manifest; return it and this invocation's runs (with their states)."""
    requested = expand_sweep(spec)
    check_run_configs(spec.preset, requested)
    if manifest_path(sweep_dir).is_file():
        manifest = read_manifest(sweep_dir)
        if manifest.preset != spec.preset:
            raise UserError(
                f"{sweep_dir} was started with --preset {manifest.preset}; use that preset or a new --out"
            )
    else:
        manifest = Manifest(preset=spec.preset)
    known = manifest.by_name()
    for run in requested:
        if run.name not in known:
            manifest.runs.append(run)
        elif known[run.name].overrides != run.overrides:
            raise UserError(
                f"run {run.name} in {sweep_dir} has other overrides ({known[run.name].overrides}); "
                "use the same --set values or a new --out"
            )
    write_manifest(sweep_dir, manifest)
    known = manifest.by_name()
    return manifest, [known[run.name] for run in requested]


def run_sweep(
    spec: SweepSpec,
    out: str | os.PathLike,
    workers: int = 1,
    backend: str = "local",
    run_fn: RunFn | None = None,
) -> Manifest:
    """Run every unfinished run of the sweep into `out`; return the final manifest."""
    if backend not in BACKENDS:
        raise UserError(f"unknown backend {backend!r}; valid backends: {', '.join(BACKENDS)}")
    if workers < 1:
        raise UserError(f"--workers must be at least 1, got {workers}")
    # Absolute, because workers (Ray trials especially) run with another working directory.
    sweep_dir = Path(out).resolve()
    _, runs = prepare_manifest(sweep_dir, spec)
    todo = [run for run in runs if run.state != "done"]
    run_fn = run_fn or train_run
    if backend == "ray":
        run_with_ray(todo, sweep_dir, spec.preset, run_fn, workers)
    else:
        run_locally(todo, sweep_dir, spec.preset, run_fn, workers)
    return read_manifest(sweep_dir)
