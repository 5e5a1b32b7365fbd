"""`maple-rl bench epoch`: one maple-preset epoch's timings and peak RSS, at a tiny scale."""

import argparse
import os

import pytest

from maple_rl.bench.epoch import measure_epoch, run_epoch_bench


def test_epoch_measurement_times_the_three_phases_of_a_real_epoch():
    # In this process (the CLI runs each mode in a fresh one); the pipelined mode is tested in
    # test_pipelined_collector.py.
    settings = {"task": "toy_point", "device": "cpu", "precision": "fp32", "seed": 0}
    result = measure_epoch(settings, 0.01, pipelined=False)
    phases = result["explore_s"] + result["train_s"]
    assert result["evaluating_epoch_s"] == pytest.approx(phases + result["eval_s"], abs=0.01)
    assert result["epoch_s"] == pytest.approx(phases + result["eval_s"] / result["eval_every"], abs=0.01)
    assert result["eval_every"] == 10  # the maple preset's
    assert min(result["explore_s"], result["train_s"], result["eval_s"]) > 0
    # The scaled budgets (20 warm-up, 30 exploration steps) are raised to one whole 150-step episode each.
    assert result["updates"] == 10 and 0 < result["replay_size"] <= 300
    assert result["peak_rss_full_1e6_replay_mb"] >= result["peak_rss_mb"] > 100
    assert result["full_1e6_replay_save_s"] > 0  # what a run with a full replay adds to each epoch
    assert result["threads"] == min(2, len(os.sched_getaffinity(0)))  # the training default, "auto"
    assert result["allocator"] in ("system", "tcmalloc")


def test_epoch_bench_rejects_a_bad_scale():
    args = argparse.Namespace(task="lift", device="cpu", precision="auto", seed=0, json=True, scale=2.0)
    with pytest.raises(ValueError, match="--scale must be in"):
        run_epoch_bench(args)
