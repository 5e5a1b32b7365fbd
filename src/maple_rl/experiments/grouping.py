"""Grouping runs: the config fields that differ between runs are the swept fields; seeds form a group."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

from maple_rl.experiments.rundata import RunData
from maple_rl.training.trainer import RESUMABLE_CHANGES

TASK_FIELD = "env.task"
# Fields that differ between seeds of one configuration without making it another configuration:
# the seed, and what a resumed run may change (run length and bookkeeping, not the algorithm).
IGNORED_FIELDS = ("seed", "maple_rl_version", *RESUMABLE_CHANGES)
# Where a run ran (`platform.cpu_model`, `platform.cpu_isa`, ...): seeds of one configuration on two
# CPUs stay one group; the report names the platforms of each group instead (`platforms`).
PLATFORM_PREFIX = "platform."


@dataclass
class RunGroup:
    """Runs that share every swept field's value (the seeds of one configuration)."""

    values: dict[str, object]
    runs: list[RunData]

    @property
    def task(self) -> str:
        """The task these runs trained on."""
        return str(self.runs[0].config.get(TASK_FIELD, "?"))

    def label(self, exclude: Sequence[str] = ()) -> str:
        """`field=value, ...` over the swept fields (minus `exclude`); the task when nothing is left."""
        parts = [
            f"{name}={format_value(value)}" for name, value in self.values.items() if name not in exclude
        ]
        return ", ".join(parts) if parts else self.task

    def platforms(self) -> str:
        """Where the seeds ran, e.g. `AMD EPYC (avx2): s0; AMD EPYC (avx512_bf16): s1`."""
        seeds: dict[str, list[str]] = {}
        for run in self.runs:
            cpu = run.config.get(f"{PLATFORM_PREFIX}cpu_model")
            where = f"{cpu} ({run.config.get(f'{PLATFORM_PREFIX}cpu_isa')})" if cpu else "not recorded"
            seeds.setdefault(where, []).append(f"s{run.seed}")
        return "; ".join(f"{where}: {', '.join(names)}" for where, names in seeds.items())


def format_value(value: object) -> str:
    """A config value as written in labels and tables."""
    if isinstance(value, tuple):
        return ",".join(map(str, value))
    return str(value)


def swept_fields(runs: Sequence[RunData]) -> list[str]:
    """Config fields whose values are not the same in all runs, in config order."""
    names: dict[str, None] = {}
    for run in runs:
        names.update(dict.fromkeys(run.config))
    return [
        name
        for name in names
        if name not in IGNORED_FIELDS
        and not name.startswith(PLATFORM_PREFIX)
        and len({_hashable(run.config.get(name)) for run in runs}) > 1
    ]


def _hashable(value: object) -> object:
    return repr(value) if isinstance(value, dict | list) else value


def _order(value: object) -> tuple:
    # Numbers sort numerically (32 < 256), everything else by its text.
    try:
        return (0, float(value), "")
    except (TypeError, ValueError):
        return (1, 0.0, format_value(value))


def group_runs(runs: Sequence[RunData]) -> tuple[list[str], list[RunGroup]]:
    """The swept fields and the groups of runs (each sorted by seed), ordered by field values."""
    fields = swept_fields(runs)
    groups: dict[tuple, RunGroup] = {}
    for run in runs:
        values = {name: run.config.get(name) for name in fields}
        key = tuple(_hashable(value) for value in values.values())
        groups.setdefault(key, RunGroup(values, [])).runs.append(run)
    for group in groups.values():
        group.runs.sort(key=lambda run: run.seed)
    ordered = sorted(
        groups.values(), key=lambda group: tuple(_order(value) for value in group.values.values())
    )
    return fields, ordered
