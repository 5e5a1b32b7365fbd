"""Report figures: learning curves over seeds (thesis Figs. 7.1, 7.2, 7.4) and primitive-sequence charts
(thesis Figs. 4.5, 7.3). Each plot function returns the data it drew, so tests can check the content."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only; no display on these machines
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib.patches import Patch  # noqa: E402

from maple_rl.experiments.grouping import RunGroup  # noqa: E402

# Fixed colour slots for the project's primitives, so a primitive has one colour in every chart.
PRIMITIVE_ORDER = ("atomic", "reach", "grasp", "push", "release", "align")


@dataclass
class LearningCurve:
    """Mean and std over seeds of one progress column, per epoch, for one group."""

    label: str
    epochs: np.ndarray
    mean: np.ndarray
    std: np.ndarray
    seeds: np.ndarray  # how many seeds have a value at each epoch


@dataclass
class SequenceChart:
    """The primitive sequences of one run's evaluation episodes at one epoch: one row per episode."""

    title: str
    epoch: int
    rows: list[list[str]]
    success: list[bool]
    solved_at: list[int | None]  # primitives executed when the task first succeeded, per episode


def learning_curve(group: RunGroup, column: str, label: str, scale: float = 1.0) -> LearningCurve:
    """Mean/std over the group's seeds at every epoch where at least one seed has a value."""
    return _curve_over_seeds([run.eval_series(column) for run in group.runs], label, scale)


def heldout_curve(group: RunGroup, label: str) -> LearningCurve:
    """Held-out success (%) of the group's checkpoints (`heldout/`), mean/std over the seeds per epoch."""
    series = []
    for run in group.runs:
        epochs = sorted(run.heldout)
        success = [np.mean([e["success"] for e in run.heldout[epoch]["episodes"]]) for epoch in epochs]
        series.append((np.array(epochs, dtype=int), np.array(success, dtype=float)))
    return _curve_over_seeds(series, label, 100.0)


def _curve_over_seeds(series: list[tuple[np.ndarray, np.ndarray]], label: str, scale: float) -> LearningCurve:
    """Per-seed (epochs, values) -> mean/std over the seeds with a value at each epoch."""
    epochs = np.unique(np.concatenate([epochs for epochs, _ in series])) if series else np.zeros(0, int)
    table = np.full((len(series), epochs.size), np.nan)
    for row, (run_epochs, values) in enumerate(series):
        table[row, np.searchsorted(epochs, run_epochs)] = values * scale
    seeds = np.sum(~np.isnan(table), axis=0)
    with np.errstate(invalid="ignore"):
        mean = np.nanmean(table, axis=0) if epochs.size else np.zeros(0)
        std = np.nanstd(table, axis=0) if epochs.size else np.zeros(0)
    return LearningCurve(label, epochs, mean, std, seeds)


def plot_learning_curves(
    curves: dict[str, list[LearningCurve]], title: str, path: Path
) -> dict[str, list[LearningCurve]]:
    """One panel per metric (e.g. return, success), one line per group with std shading; saves a PNG.

    Panels go two to a row; a metric named "... (log scale)" gets a logarithmic axis.
    """
    rows = (len(curves) + 1) // 2
    fig, axes = plt.subplots(rows, min(len(curves), 2), figsize=(12, 4 * rows), squeeze=False)
    for ax, (metric, metric_curves) in zip(axes.flat, curves.items(), strict=False):
        for curve in metric_curves:
            (line,) = ax.plot(curve.epochs, curve.mean, label=curve.label)
            ax.fill_between(
                curve.epochs,
                curve.mean - curve.std,
                curve.mean + curve.std,
                color=line.get_color(),
                alpha=0.2,
            )
        ax.set_xlabel("epoch")
        ax.set_ylabel(metric)
        if "%" in metric:  # rates keep their full scale, so a flat 0 % reads as 0 %, not as noise
            ax.set_ylim(-3, 103)
        if metric.endswith("(log scale)"):  # temperatures move by orders of magnitude
            ax.set_yscale("log")
        ax.grid(alpha=0.3)
    for ax in axes.flat[len(curves) :]:  # an odd number of panels leaves one empty
        ax.set_visible(False)
    axes[0][0].legend(fontsize="small")
    fig.suptitle(title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return curves


def primitive_colors(names: Sequence[str]) -> dict[str, tuple]:
    """A colour per primitive name: fixed slots for the known primitives, the next free ones for others."""
    palette = plt.get_cmap("tab20").colors
    # tab20 pairs a dark and a light shade; the dark shades (even indices) first, for contrast.
    slots = list(palette[0::2]) + list(palette[1::2])
    extra = sorted(set(names) - set(PRIMITIVE_ORDER))
    ordered = list(PRIMITIVE_ORDER) + extra
    return {name: slots[ordered.index(name) % len(slots)] for name in ordered if name in set(names)}


def sequence_chart(title: str, epoch: int, episodes: list[dict]) -> SequenceChart:
    """The chart's data from one epoch's evaluation episodes (`eval/epoch_NNNNN.json`)."""
    rows = [list(episode["primitives"]) for episode in episodes]
    success = [bool(episode.get("success", False)) for episode in episodes]
    return SequenceChart(title, epoch, rows, success, [episode.get("solved_at") for episode in episodes])


def plot_sequence_chart(chart: SequenceChart, colors: dict[str, tuple], path: Path) -> SequenceChart:
    """One row per episode, one coloured block per primitive, a black bar where the task was first
    solved (episodes run on to the horizon after success), success marked on the right; saves a PNG."""
    longest = max((len(row) for row in chart.rows), default=1)
    fig, ax = plt.subplots(figsize=(max(6.0, 0.12 * longest + 2), 0.35 * len(chart.rows) + 1.5))
    for i, row in enumerate(chart.rows):
        y = len(chart.rows) - 1 - i  # first episode on top
        ax.barh(
            [y] * len(row),
            [1] * len(row),
            left=np.arange(len(row)),
            color=[colors[n] for n in row],
            edgecolor="white",  # separates repeats of one primitive
            linewidth=0.5,
            height=0.8,
        )
        if chart.solved_at[i] is not None:
            ax.plot([chart.solved_at[i]] * 2, [y - 0.45, y + 0.45], color="black", linewidth=2)
        ax.text(longest + 0.5, y, "success" if chart.success[i] else "fail", va="center", fontsize="small")
    ax.set_yticks(range(len(chart.rows)), [f"ep {i}" for i in reversed(range(len(chart.rows)))])
    ax.set_xlim(0, longest + 6)
    ax.set_xlabel("primitive step")
    used = [name for name in colors if any(name in row for row in chart.rows)]
    ax.legend(
        handles=[Patch(color=colors[name], label=name) for name in used],
        loc="upper center",
        bbox_to_anchor=(0.5, -0.25),
        ncol=len(used) or 1,
        fontsize="small",
    )
    ax.set_title(chart.title)
    fig.tight_layout()
    fig.savefig(path, dpi=100)
    plt.close(fig)
    return chart
