"""Report tables: final success over seeds (thesis Tables 7.1 and 7.3), clutter evaluations (Table 7.2),
resident memory per run."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass, field

import numpy as np

from maple_rl.experiments.grouping import TASK_FIELD, RunGroup
from maple_rl.experiments.rundata import EVAL_RETURN, EVAL_SUCCESS, STAGE_PREFIX, RunData
from maple_rl.experiments.stats import bootstrap_ci, iqm, mean_std
from maple_rl.training.run_log import MEMORY_COLUMNS

CLUTTER_ORDER = ("none", "low", "high")
TRAINER_RSS, COLLECTOR_RSS = MEMORY_COLUMNS
SOAK_EPOCH = 10  # the early epoch a run's resident memory is compared against


@dataclass
class Summary:
    """Per-seed values of one quantity and their mean, std, IQM and IQM bootstrap CI."""

    values: list[float]
    mean: float
    std: float
    iqm: float
    ci: tuple[float, float]

    @classmethod
    def of(cls, values: Sequence[float]) -> Summary:
        """Summarize the finite values (seeds without a value are left out)."""
        finite = [float(v) for v in values if np.isfinite(v)]
        mean, std = mean_std(finite)
        return cls(finite, mean, std, iqm(finite), bootstrap_ci(finite))

    def mean_std_text(self) -> str:
        """`mean ± std` with one decimal, or `-` without values."""
        return f"{self.mean:.1f} ± {self.std:.1f}" if self.values else "-"

    def iqm_text(self) -> str:
        """`IQM [low, high]` with one decimal, or `-` without values."""
        return f"{self.iqm:.1f} [{self.ci[0]:.1f}, {self.ci[1]:.1f}]" if self.values else "-"


@dataclass
class Table:
    """A titled table of text cells, written as Markdown."""

    title: str
    headers: list[str]
    rows: list[list[str]] = field(default_factory=list)

    def to_markdown(self) -> str:
        """The table as a GitHub-flavoured Markdown table under a bold title."""
        lines = [f"**{self.title}**", "", "| " + " | ".join(self.headers) + " |"]
        lines.append("|" + "---|" * len(self.headers))
        lines += ["| " + " | ".join(row) + " |" for row in self.rows]
        return "\n".join(lines)


def final_value(run: RunData, column: str, window: int = 1) -> float:
    """Mean of the last `window` evaluated values of a progress column (NaN if never evaluated)."""
    _, values = run.eval_series(column)
    return float(values[-window:].mean()) if values.size else float("nan")


def final_summary(group: RunGroup, column: str, scale: float = 1.0, window: int = 1) -> Summary:
    """The group's final values of `column` over its seeds."""
    return Summary.of([scale * final_value(run, column, window) for run in group.runs])


def success_pivot_table(groups: Sequence[RunGroup], window: int = 1) -> Table:
    """Final success (%), rows = tasks, columns = the other swept values (thesis Table 7.1)."""
    columns = list(dict.fromkeys(group.label(exclude=[TASK_FIELD]) for group in groups))
    tasks = list(dict.fromkeys(group.task for group in groups))
    cells = {
        (g.task, g.label(exclude=[TASK_FIELD])): final_summary(g, EVAL_SUCCESS, 100.0, window) for g in groups
    }
    table = Table("Final success rate (%), mean ± std over seeds", ["task", *columns])
    for task in tasks:
        row = [cells[(task, c)].mean_std_text() if (task, c) in cells else "" for c in columns]
        table.rows.append([task, *row])
    return table


def detail_table(groups: Sequence[RunGroup], window: int = 1) -> Table:
    """Per group: seeds, final success mean ± std and IQM [95 % CI], final return mean ± std."""
    table = Table(
        "Final evaluation per configuration (success in %)",
        ["configuration", "seeds", "success", "success IQM [95% CI]", "return"],
    )
    for group in groups:
        success = final_summary(group, EVAL_SUCCESS, 100.0, window)
        returns = final_summary(group, EVAL_RETURN, 1.0, window)
        table.rows.append(
            [
                group.label(),
                str(len(group.runs)),
                success.mean_std_text(),
                success.iqm_text(),
                returns.mean_std_text(),
            ]
        )
    return table


def _steps_at(run: RunData, epoch: int) -> float:
    """The low-level steps the run had collected by the end of `epoch`."""
    return float(run.progress["env_steps"][np.flatnonzero(run.progress["epoch"] == epoch)[0]])


def sample_efficiency_table(groups: Sequence[RunGroup], threshold: float) -> Table | None:
    """Per group: the epochs (and low-level steps) to the first evaluation at >= `threshold` % success.

    A seed that never gets there counts as "> its last evaluated epoch"; the mean is over the seeds that
    got there. None when no run has evaluations.
    """
    table = Table(
        f"Epochs to the first evaluation at >= {threshold:g} % success",
        ["configuration", "seeds reaching it", "epoch per seed", "mean epoch", "mean env steps"],
    )
    for group in groups:
        cells, epochs, steps = [], [], []
        for run in group.runs:
            evaluated, success = run.eval_series(EVAL_SUCCESS)
            if not evaluated.size:
                continue
            reached = np.flatnonzero(success >= threshold / 100.0)
            if not reached.size:
                cells.append(f"> {evaluated[-1]} (s{run.seed})")
                continue
            epoch = int(evaluated[reached[0]])
            cells.append(f"{epoch} (s{run.seed})")
            epochs.append(epoch)
            steps.append(_steps_at(run, epoch))
        if cells:
            count = f"{len(epochs)} of {len(cells)}"
            mean_epoch = f"{np.mean(epochs):.1f}" if epochs else "-"
            mean_steps = f"{np.mean(steps):,.0f}" if steps else "-"
            table.rows.append([group.label(), count, ", ".join(cells), mean_epoch, mean_steps])
    return table if table.rows else None


def run_table(groups: Sequence[RunGroup]) -> Table | None:
    """Per run: its last logged epoch, its best evaluation (the earliest of equals) with the low-level
    steps collected by then, and its last evaluation; None when no run has evaluations."""
    table = Table(
        "Each run's best and last evaluation (success in %)",
        ["configuration", "seed", "epochs logged", "best (epoch, env steps)", "last (epoch)"],
    )
    for group in groups:
        for run in group.runs:
            evaluated, success = run.eval_series(EVAL_SUCCESS)
            if not evaluated.size:
                continue
            best = int(np.argmax(success))
            steps = _steps_at(run, int(evaluated[best]))
            table.rows.append(
                [
                    group.label(),
                    str(run.seed),
                    f"0-{int(run.progress['epoch'][-1])}",
                    f"{100 * success[best]:.0f} ({evaluated[best]}, {steps:,.0f})",
                    f"{100 * success[-1]:.0f} ({evaluated[-1]})",
                ]
            )
    return table if table.rows else None


def staged_table(groups: Sequence[RunGroup], window: int = 1) -> Table | None:
    """Final staged success (%) per `eval/stage/<name>` column (thesis Table 7.3); None without stages."""
    stages = list(
        dict.fromkeys(stage for group in groups for run in group.runs for stage in run.stage_names())
    )
    if not stages:
        return None
    table = Table("Final staged success rate (%), mean ± std over seeds", ["configuration", *stages])
    for group in groups:
        cells = [
            final_summary(group, STAGE_PREFIX + stage, 100.0, window).mean_std_text() for stage in stages
        ]
        table.rows.append([group.label(), *cells])
    return table


def evaluation_history_tables(groups: Sequence[RunGroup]) -> list[Table]:
    """One table per task: every evaluated epoch's success and staged success (%), mean over the
    seeds evaluated at that epoch, one column per configuration."""
    tables = []
    for task in dict.fromkeys(group.task for group in groups):
        task_groups = [group for group in groups if group.task == task]
        stages = {
            id(g): list(dict.fromkeys(stage for run in g.runs for stage in run.stage_names()))
            for g in task_groups
        }
        series = {id(g): [_evaluations(run, stages[id(g)]) for run in g.runs] for g in task_groups}
        epochs = sorted({epoch for g in task_groups for per_run in series[id(g)] for epoch in per_run})
        if not epochs:
            continue
        headers = ["epoch"]
        for group in task_groups:
            detail = f" ({' / '.join(stages[id(group)])})" if stages[id(group)] else ""
            headers.append(f"{group.label(exclude=[TASK_FIELD])}: success{detail}")
        table = Table(
            f"{task}: every evaluation, success (%) and (staged success, %), mean over seeds", headers
        )
        for epoch in epochs:
            cells = []
            for group in task_groups:
                values = [per_run[epoch] for per_run in series[id(group)] if epoch in per_run]
                if not values:
                    cells.append("-")
                    continue
                success, *staged = (_percent(column) for column in np.array(values).T)
                cells.append(f"{success} ({' / '.join(staged)})" if staged else success)
            table.rows.append([str(epoch), *cells])
        tables.append(table)
    return tables


def heldout_table(groups: Sequence[RunGroup]) -> Table | None:
    """Per checkpoint epoch, each run's held-out evaluation (`heldout/`): success and staged success
    (%) over its episodes, one column per run; None when no run has one."""
    runs = [(group, run) for group in groups for run in group.runs if run.heldout]
    if not runs:
        return None
    firsts = [next(iter(run.heldout.values()))["episodes"] for _, run in runs]
    stages = [list(first[0]["stage_success"]) if first else [] for first in firsts]
    headers = ["checkpoint epoch"] + [
        f"{group.label()}, seed {run.seed}: success" + (f" ({' / '.join(names)})" if names else "")
        for (group, run), names in zip(runs, stages, strict=True)
    ]
    table = Table("Held-out evaluations of saved checkpoints, success (%) and (staged success, %)", headers)
    for epoch in sorted({epoch for _, run in runs for epoch in run.heldout}):
        cells = []
        for (_, run), names in zip(runs, stages, strict=True):
            episodes = run.heldout.get(epoch, {}).get("episodes", [])
            if not episodes:
                cells.append("-")
                continue
            success = _percent(np.array([float(e["success"]) for e in episodes]))
            staged = [
                _percent(np.array([float(e["stage_success"].get(stage, np.nan)) for e in episodes]))
                for stage in names
            ]
            cells.append(f"{success} ({' / '.join(staged)})" if staged else success)
        table.rows.append([str(epoch), *cells])
    return table


def _evaluations(run: RunData, stages: list[str]) -> dict[int, list[float]]:
    """Epoch -> [success, each stage's success (NaN where the run has no such column)], fractions."""
    epochs, success = run.eval_series(EVAL_SUCCESS)
    missing = np.full(len(run.progress["epoch"]), np.nan)
    columns = [run.progress.get(STAGE_PREFIX + stage, missing) for stage in stages]
    rows = {int(epoch): row for row, epoch in enumerate(run.progress["epoch"].astype(int))}
    return {
        int(epoch): [value, *(column[rows[int(epoch)]] for column in columns)]
        for epoch, value in zip(epochs, success, strict=True)
    }


def _percent(fractions: np.ndarray) -> str:
    """The mean of the finite fractions in %, rounded; "-" when none is finite."""
    finite = fractions[np.isfinite(fractions)]
    return f"{100.0 * finite.mean():.0f}" if finite.size else "-"


def clutter_summaries(group: RunGroup) -> dict[str, Summary]:
    """Per clutter level: the success rates (%) of every evaluation run of every seed, pooled."""
    levels = sorted(
        {level for run in group.runs for level in run.clutter},
        key=lambda level: (
            CLUTTER_ORDER.index(level) if level in CLUTTER_ORDER else len(CLUTTER_ORDER),
            level,
        ),
    )
    return {
        level: Summary.of(
            [
                100.0 * evaluation["success_rate"]
                for run in group.runs
                for evaluation in run.clutter.get(level, {}).get("runs", [])
            ]
        )
        for level in levels
    }


def clutter_table(groups: Sequence[RunGroup]) -> Table | None:
    """Success (%) under each clutter level, mean ± std over evaluation runs (thesis Table 7.2)."""
    summaries = {group.label(): clutter_summaries(group) for group in groups}
    levels = list(dict.fromkeys(level for per_level in summaries.values() for level in per_level))
    if not levels:
        return None
    table = Table(
        "Success rate (%) with clutter, mean ± std over evaluation runs", ["configuration", *levels]
    )
    for label, per_level in summaries.items():
        if per_level:
            table.rows.append(
                [label, *(per_level[level].mean_std_text() if level in per_level else "" for level in levels)]
            )
    return table


def memory_table(groups: Sequence[RunGroup]) -> Table | None:
    """Per run: the trainer's resident memory (MB) after epoch 10, after its last epoch and at its peak,
    and the pipelined collector's after its last epoch; None when no run logged it."""
    table = Table(
        "Resident memory per run (MB, progress.csv `mem/*`)",
        ["configuration", "seed", f"epoch {SOAK_EPOCH}", "last epoch", "peak", "collector, last epoch"],
    )
    for group in groups:
        for run in group.runs:
            epochs, rss = run.eval_series(TRAINER_RSS)
            if not rss.size:
                continue
            early = rss[epochs == SOAK_EPOCH]
            collector = run.eval_series(COLLECTOR_RSS)[1]
            table.rows.append(
                [
                    group.label(),
                    str(run.seed),
                    f"{early[0]:,.0f}" if early.size else "-",
                    f"{rss[-1]:,.0f} (epoch {epochs[-1]})",
                    f"{rss.max():,.0f}",
                    f"{collector[-1]:,.0f}" if collector.size else "-",
                ]
            )
    return table if table.rows else None
