"""Sweeps: grid expansion, manifest states, skip-finished/resume, worker pinning (stand-in run functions)."""

from __future__ import annotations

import json
import os
import sys
from pathlib import Path

import pytest

from maple_rl.errors import UserError
from maple_rl.experiments.manifest import read_manifest
from maple_rl.experiments.sweep import SweepSpec, expand_sweep, parse_grid, run_sweep


def write_checkpointed_run(
    preset: str, overrides: dict[str, str], slot: Path, resume_from: Path | None
) -> Path:
    """Stand-in trainer: a run directory in the slot (as train(out=slot) makes), a checkpoint, a call log."""
    run_dir = resume_from or slot / f"run_{overrides['seed']}"
    (run_dir / "checkpoints").mkdir(parents=True, exist_ok=True)
    (run_dir / "config.json").write_text(json.dumps({"seed": int(overrides["seed"])}))
    (run_dir / "checkpoints" / "latest.pt").write_text("checkpoint")
    with open(slot / "calls.jsonl", "a") as handle:
        handle.write(
            json.dumps({"preset": preset, "overrides": overrides, "resume_from": str(resume_from)}) + "\n"
        )
    return run_dir


def record_affinity(preset: str, overrides: dict[str, str], slot: Path, resume_from: Path | None) -> Path:
    """Stand-in trainer for worker processes: records the CPUs it may run on and its process id."""
    slot.mkdir(parents=True, exist_ok=True)
    affinity = {"cpus": sorted(os.sched_getaffinity(0)), "pid": os.getpid()}
    (slot / "affinity.json").write_text(json.dumps(affinity))
    return slot


def calls(slot: Path) -> list[dict]:
    path = slot / "calls.jsonl"
    return [json.loads(line) for line in path.read_text().splitlines()] if path.exists() else []


def test_grid_expansion_is_the_cartesian_product_with_readable_names():
    spec = SweepSpec(
        tasks=["lift", "stack"],
        grid=parse_grid(["sac.hidden_size=32,64", "env.reward_multipliers=maple,uniform"]),
        seeds=3,
        preset="smoke",
        fixed={"epochs": "2"},
    )
    runs = expand_sweep(spec)
    assert len(runs) == 2 * 2 * 2 * 3
    assert len({run.name for run in runs}) == len(runs)
    assert runs[0].name == "lift__sac.hidden_size=32__env.reward_multipliers=maple__s0"
    assert runs[-1].name == "stack__sac.hidden_size=64__env.reward_multipliers=uniform__s2"
    assert runs[4].overrides == {
        "epochs": "2",
        "env.task": "lift",
        "sac.hidden_size": "32",
        "env.reward_multipliers": "uniform",
        "seed": "1",
    }
    combos = {
        (r.overrides["env.task"], r.overrides["sac.hidden_size"], r.overrides["env.reward_multipliers"])
        for r in runs
    }
    assert len(combos) == 8


@pytest.mark.parametrize(
    "items, message",
    [
        (["sac.hidden_size"], "field=value"),
        (["seed=1,2"], "--seeds"),
        (["sac.hidden_size=32", "sac.hidden_size=64"], "given twice"),
    ],
)
def test_bad_grid_arguments_say_what_to_fix(items, message):
    with pytest.raises(ValueError, match=message):
        parse_grid(items)


@pytest.mark.parametrize(
    "grid, fixed, message",
    [
        ({"sac.hidden_size": ["32", "oops"]}, {}, r"hidden_size=oops__s0: sac.hidden_size must be int"),
        ({}, {"sac.gama": "0.9"}, r"unknown config field 'sac.gama'"),
    ],
)
def test_a_bad_field_or_value_in_any_run_refuses_the_sweep_before_it_starts(tmp_path, grid, fixed, message):
    spec = SweepSpec(tasks=["toy_point"], grid=grid, seeds=2, preset="smoke", fixed=fixed)
    with pytest.raises(UserError, match=message):
        run_sweep(spec, tmp_path / "sweep", run_fn=write_checkpointed_run)
    assert not (tmp_path / "sweep").exists()  # no manifest, no run directory


def test_manifest_records_done_and_failed_runs(tmp_path):
    def fail_on_seed_1(preset, overrides, slot, resume_from):
        if overrides["seed"] == "1":
            raise RuntimeError("diverged")
        return write_checkpointed_run(preset, overrides, slot, resume_from)

    spec = SweepSpec(tasks=["lift"], grid={"sac.hidden_size": ["32", "64"]}, seeds=2, preset="smoke")
    manifest = run_sweep(spec, tmp_path / "sweep", run_fn=fail_on_seed_1)
    states = {run.name: run.state for run in manifest.runs}
    assert states == {
        "lift__sac.hidden_size=32__s0": "done",
        "lift__sac.hidden_size=32__s1": "failed",
        "lift__sac.hidden_size=64__s0": "done",
        "lift__sac.hidden_size=64__s1": "failed",
    }
    on_disk = json.loads((tmp_path / "sweep" / "manifest.json").read_text())
    failed = [run for run in on_disk["runs"] if run["state"] == "failed"]
    assert failed[0]["error"] == "RuntimeError: diverged"
    assert {"name", "overrides", "dir", "state"} <= set(on_disk["runs"][0])
    assert not list((tmp_path / "sweep").glob(".manifest.*.tmp"))  # atomic writes leave no temp files


def test_rerun_skips_finished_runs_and_resumes_the_interrupted_one(tmp_path):
    sweep_dir = tmp_path / "sweep"
    spec = SweepSpec(tasks=["toy_point"], grid={"sac.hidden_size": ["32"]}, seeds=3, preset="smoke")

    def interrupted_at_seed_1(preset, overrides, slot, resume_from):
        run_dir = write_checkpointed_run(preset, overrides, slot, resume_from)
        if overrides["seed"] == "1":
            raise KeyboardInterrupt  # Ctrl-C in the middle of the second run
        return run_dir

    with pytest.raises(KeyboardInterrupt):
        run_sweep(spec, sweep_dir, run_fn=interrupted_at_seed_1)
    states = [run.state for run in read_manifest(sweep_dir).runs]
    assert states == ["done", "running", "pending"]

    manifest = run_sweep(spec, sweep_dir, run_fn=write_checkpointed_run)
    assert [run.state for run in manifest.runs] == ["done", "done", "done"]
    assert [run.dir for run in manifest.runs] == [
        f"{run.name}/run_{i}" for i, run in enumerate(manifest.runs)
    ]
    s0, s1, s2 = (sweep_dir / run.name for run in manifest.runs)
    assert [call["resume_from"] for call in calls(s0)] == ["None"]  # finished: not run again
    # Interrupted: resumed from the run directory it left, with its checkpoint.
    assert [call["resume_from"] for call in calls(s1)] == ["None", str(s1 / "run_1")]
    assert [call["resume_from"] for call in calls(s2)] == ["None"]
    assert calls(s1)[1]["overrides"]["seed"] == "1" and calls(s1)[1]["preset"] == "smoke"

    # A third invocation has nothing left to do.
    run_sweep(spec, sweep_dir, run_fn=write_checkpointed_run)
    assert len(calls(s1)) == 2


def test_rerun_with_other_fixed_overrides_is_refused(tmp_path):
    spec = SweepSpec(tasks=["lift"], seeds=1, preset="smoke", fixed={"epochs": "2"})
    run_sweep(spec, tmp_path, run_fn=write_checkpointed_run)
    spec.fixed = {"epochs": "3"}
    with pytest.raises(ValueError, match="other overrides"):
        run_sweep(spec, tmp_path, run_fn=write_checkpointed_run)


@pytest.mark.skipif(len(os.sched_getaffinity(0)) < 2, reason="needs two CPUs")
def test_parallel_workers_are_each_pinned_to_one_cpu(tmp_path):
    spec = SweepSpec(tasks=["lift"], seeds=4, preset="smoke")
    manifest = run_sweep(spec, tmp_path, workers=2, run_fn=record_affinity)
    assert [run.state for run in manifest.runs] == ["done"] * 4
    records = [json.loads((tmp_path / run.name / "affinity.json").read_text()) for run in manifest.runs]
    assert all(len(record["cpus"]) == 1 for record in records)
    assert {record["cpus"][0] for record in records} == set(sorted(os.sched_getaffinity(0))[:2])
    assert len({record["pid"] for record in records}) == 4  # a fresh process per run
    assert os.getpid() not in {record["pid"] for record in records}


def test_more_workers_than_cpus_is_refused(tmp_path):
    spec = SweepSpec(tasks=["lift"], seeds=1, preset="smoke")
    with pytest.raises(ValueError, match="CPUs"):
        run_sweep(spec, tmp_path, workers=len(os.sched_getaffinity(0)) + 1, run_fn=record_affinity)


def test_ray_backend_without_ray_says_how_to_install_it(tmp_path, monkeypatch):
    monkeypatch.setitem(sys.modules, "ray", None)  # a None entry makes `import ray` fail, as if absent
    spec = SweepSpec(tasks=["lift"], seeds=1, preset="smoke")
    with pytest.raises(ValueError, match=r"pip install maple-rl\[ray\]"):
        run_sweep(spec, tmp_path, backend="ray", run_fn=record_affinity)


def test_real_tiny_sweep_on_toy_point_trains_skips_and_reports(tmp_path):
    from maple_rl.experiments.report import build_report

    spec = SweepSpec(tasks=["toy_point"], grid={"sac.hidden_size": ["16", "32"]}, seeds=1, preset="smoke")
    manifest = run_sweep(spec, tmp_path / "sweep")
    assert [run.state for run in manifest.runs] == ["done", "done"]
    run_dirs = [tmp_path / "sweep" / run.dir for run in manifest.runs]
    assert all((run_dir / "checkpoints" / "latest.pt").is_file() for run_dir in run_dirs)
    configs = [json.loads((run_dir / "config.json").read_text()) for run_dir in run_dirs]
    assert [config["sac"]["hidden_size"] for config in configs] == [16, 32]

    again = run_sweep(spec, tmp_path / "sweep")  # everything is done: nothing reruns
    assert [run.dir for run in again.runs] == [run.dir for run in manifest.runs]

    report = build_report([tmp_path / "sweep"], tmp_path / "report")
    assert report.swept_fields == ["sac.hidden_size"]
    assert report.tables[0].headers == ["task", "sac.hidden_size=16", "sac.hidden_size=32"]
    assert len(report.charts) == 2 * len(report.groups[0].runs[0].eval_epochs[:3])
