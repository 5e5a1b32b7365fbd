"""The sweep's Ray Tune backend on a real tiny sweep: trials train, re-runs skip finished runs, failures."""

from __future__ import annotations

import csv
import json
import os
from collections import Counter
from pathlib import Path

import pytest

# Local-only Ray (its mode on macOS/Windows): on Linux it otherwise binds its servers to the machine's
# routed address instead of loopback. Read when ray is imported, so set before the import.
os.environ.setdefault("RAY_ENABLE_WINDOWS_OR_OSX_CLUSTER", "0")
ray = pytest.importorskip("ray")

from maple_rl.cli.main import main  # noqa: E402  (after importorskip: without ray the module is skipped)
from maple_rl.experiments.manifest import Manifest, read_manifest  # noqa: E402
from maple_rl.experiments.sweep import SweepSpec, run_sweep  # noqa: E402

SMOKE_EPOCHS = 2  # epochs of the smoke preset
# env.horizon values: a 100-step episode does not fit the smoke preset's 80-step warm-up, which the
# config alone cannot tell (the sweep checks every run's config before it starts), so the trainer
# refuses it inside its trial.
GOOD, BAD = ["20", "40"], "100"
# A relative path on purpose: trials must resolve it against the sweep command's directory.
SPEC = SweepSpec(
    tasks=["toy_point"],
    grid={"env.horizon": [*GOOD, BAD]},
    seeds=1,
    preset="smoke",
    fixed={"prior.file": "prior.json"},
)
CLI_ARGS = [
    "sweep",
    "--tasks",
    "toy_point",
    "--grid",
    f"env.horizon={','.join([*GOOD, BAD])}",
    "--seeds",
    "1",
    "--preset",
    "smoke",
    "--set",
    "prior.file=prior.json",
    "--backend",
    "ray",
]


@pytest.fixture(scope="module")
def local_ray():
    """A small local Ray for this module: one CPU, loopback only, no dashboard, no usage stats, quiet."""
    # Before ray.init, this is the address Ray would bind to; never start it on another one.
    assert ray.util.get_node_ip_address() == "127.0.0.1", "ray was imported before local-only mode was set"
    with pytest.MonkeyPatch.context() as patch:
        patch.setenv("RAY_USAGE_STATS_ENABLED", "0")
        ray.init(num_cpus=1, include_dashboard=False, log_to_driver=False, configure_logging=False)
        try:
            yield
        finally:
            ray.shutdown()


@pytest.fixture(scope="module")
def ray_sweep(local_ray, tmp_path_factory) -> tuple[Path, Manifest]:
    """The sweep run once through Ray from a working directory holding prior.json: (that dir, manifest)."""
    base = tmp_path_factory.mktemp("ray_sweep")
    (base / "prior.json").write_text(json.dumps(["move", "press"]))
    with pytest.MonkeyPatch.context() as patch:
        patch.chdir(base)
        manifest = run_sweep(SPEC, base / "sweep", backend="ray")
    return base, manifest


def progress_epochs(run_dir: Path) -> list[int]:
    """The epoch column of a run's progress.csv."""
    with open(run_dir / "progress.csv", newline="") as handle:
        return [int(row["epoch"]) for row in csv.DictReader(handle)]


def tune_trials(sweep_dir: Path) -> list[tuple[str, str]]:
    """(run name, reported run_state) of every Tune trial the sweep started, from Tune's own files."""
    trials = []
    for params in sorted((sweep_dir / "ray").rglob("params.json")):
        result = json.loads((params.parent / "result.json").read_text().splitlines()[-1])
        trials.append((json.loads(params.read_text())["run"], result["run_state"]))
    return trials


def test_ray_trials_train_their_runs_and_record_the_failing_one(ray_sweep):
    base, manifest = ray_sweep
    sweep_dir = base / "sweep"
    names = [f"toy_point__env.horizon={value}__s0" for value in [*GOOD, BAD]]
    assert [run.name for run in manifest.runs] == names
    assert [run.state for run in manifest.runs] == ["done", "done", "failed"]
    assert manifest.runs[2].error.startswith(
        f"UserError: warmup_steps 80 is shorter than one episode (env.horizon {BAD}"
    )
    assert read_manifest(sweep_dir).runs == manifest.runs  # what run_sweep returned is what is on disk

    for run, horizon in zip(manifest.runs[:2], GOOD, strict=True):
        run_dir = sweep_dir / run.dir
        assert run_dir.parent == sweep_dir / run.name  # the trainer's run directory inside the slot
        assert progress_epochs(run_dir) == list(range(SMOKE_EPOCHS))
        config = json.loads((run_dir / "config.json").read_text())
        assert config["env"]["horizon"] == int(horizon)
        assert config["prior"]["file"] == "prior.json"  # found, although Tune runs trials elsewhere
        assert (run_dir / "checkpoints" / "latest.pt").is_file()
    assert sorted(tune_trials(sweep_dir)) == sorted(zip(names, ["done", "done", "failed"], strict=True))


def test_ray_rerun_skips_finished_runs_and_retries_only_the_failed_one(ray_sweep, monkeypatch, capsys):
    base, first = ray_sweep
    sweep_dir = base / "sweep"
    finished = [sweep_dir / run.dir for run in first.runs if run.state == "done"]
    before = {run_dir: (run_dir / "progress.csv").stat().st_mtime_ns for run_dir in finished}

    monkeypatch.chdir(base)
    assert main([*CLI_ARGS, "--out", str(sweep_dir)]) == 1  # the failing run still fails
    assert f"failed: toy_point__env.horizon={BAD}__s0: UserError" in capsys.readouterr().out

    again = read_manifest(sweep_dir)
    assert [(run.state, run.dir, run.error) for run in again.runs] == [
        (run.state, run.dir, run.error) for run in first.runs
    ]
    assert {run_dir: (run_dir / "progress.csv").stat().st_mtime_ns for run_dir in finished} == before
    assert all(progress_epochs(run_dir) == list(range(SMOKE_EPOCHS)) for run_dir in finished)
    # No second run directory in a finished slot, and no second trial for it in Tune's files.
    assert all(len(list(run_dir.parent.glob("*/config.json"))) == 1 for run_dir in finished)
    counts = Counter(name for name, _ in tune_trials(sweep_dir))
    assert counts == {run.name: 2 if run.state == "failed" else 1 for run in first.runs}
