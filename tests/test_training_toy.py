"""Hybrid SAC, run through the trainer, learns toy_point (move onto the goal, then press)."""

import csv
import time

import pytest

from maple_rl.training import apply_overrides, load_preset, train

# Small networks and a larger learning rate than MAPLE's so the toy is solved in about a minute on one CPU.
TOY_CONFIG = {
    "env.task": "toy_point",
    "env.horizon": "4",
    "env.horizon_unit": "primitives",
    "env.affordance_penalty": "2",
    "budget_unit": "primitives",
    "warmup_steps": "400",
    "expl_steps_per_epoch": "100",
    "updates_per_epoch": "200",
    "eval_every": "2",
    "eval_steps": "200",  # 50 deterministic episodes of 4 primitives
    "epochs": "29",
    "checkpoint_every": "100",
    "sac.hidden_size": "64",
    "sac.batch_size": "128",
    "sac.lr": "1e-3",
    "sac.gamma": "0.9",
    "sac.tau": "0.01",
    "sac.entropy_switch_epoch": "-1",
    "sac.precision": "fp32",
    "torch_threads": "1",  # a one-CPU budget: on a loaded machine two threads burn CPU waiting
    "seed": "0",
}


def test_hybrid_sac_solves_toy_point_within_two_cpu_minutes_and_stops_there(tmp_path):
    start = time.process_time()  # CPU time: the budget is two CPU minutes, whatever the load
    # The budget is the CPU time; epochs only cap it (seed 0 stops by epoch 28 on an AVX2 CPU, at 30 on an
    # AVX-512 one, whose fp32 kernels round differently).
    stopping = {"epochs": "49", "stop_success": "0.9", "stop_evals": "2"}
    cfg = apply_overrides(load_preset("smoke"), {**TOY_CONFIG, **stopping})
    run_dir = train(cfg, out=tmp_path)
    elapsed = time.process_time() - start
    evaluations = _evaluations(run_dir)
    assert float(evaluations[0]["eval/success_rate"]) < 0.2  # the untrained policy does not solve it
    success = [float(row["eval/success_rate"]) for row in evaluations]
    assert int(evaluations[-1]["eval/episodes"]) == 50
    assert success[-2:] >= [0.9, 0.9], success
    assert not any(a >= 0.9 and b >= 0.9 for a, b in zip(success[:-2], success[1:-1], strict=True)), success
    assert elapsed < 120
    with (run_dir / "progress.csv").open() as f:
        rows = list(csv.DictReader(f))
    # It stopped at the second such evaluation, and the process's resident memory is logged every epoch.
    assert rows[-1]["epoch"] == evaluations[-1]["epoch"]
    assert all(0 < float(row["mem/rss_mb"]) < 4096 for row in rows)
    train(cfg, out=tmp_path, resume=run_dir)  # a stopped run stays stopped
    assert len(_evaluations(run_dir)) == len(evaluations)


def _evaluations(run_dir):
    with (run_dir / "progress.csv").open() as f:
        return [row for row in csv.DictReader(f) if row["eval/success_rate"]]


def test_bf16_without_bf16_units_is_refused_before_a_run_directory_exists(tmp_path, monkeypatch):
    monkeypatch.setenv("MAPLE_RL_CPU_BF16", "0")  # the AVX2-only CPU's case, on any CPU
    cfg = apply_overrides(load_preset("smoke"), {**TOY_CONFIG, "sac.precision": "bf16"})
    with pytest.raises(ValueError, match="needs bf16 hardware.*use 'auto'"):
        train(cfg, out=tmp_path / "runs")
    assert not (tmp_path / "runs").exists()
