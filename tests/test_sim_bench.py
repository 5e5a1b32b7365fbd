"""`maple-rl bench sim`: both paths run the same primitives to the same step counts, and the ratios add up."""

import argparse

import pytest

from maple_rl.bench import sim as sim_bench
from maple_rl.bench.sim import run_sim_bench


def test_sim_bench_times_both_paths_on_the_same_primitives(monkeypatch):
    monkeypatch.setattr(sim_bench, "WARMUP_PRIMITIVES", 1)  # keep the test to a few seconds
    result = run_sim_bench(argparse.Namespace(task="lift", primitives=3, seed=0))
    fast, reference = result["fast"], result["reference"]
    # Same primitives from the same reset: the fast path executes exactly the reference's steps.
    assert fast["low_level_steps"] == reference["low_level_steps"] > 0
    assert result["speedup"] == pytest.approx(fast["steps_per_s"] / reference["steps_per_s"])
    floor = result["physics_only"]["steps_per_s"]
    assert result["fast_share_of_physics_floor"] == pytest.approx(fast["steps_per_s"] / floor)
    assert result["physics_floor_speedup"] == pytest.approx(floor / reference["steps_per_s"])


def test_sim_bench_rejects_a_non_positive_primitive_count():
    with pytest.raises(ValueError, match="--primitives"):
        run_sim_bench(argparse.Namespace(task="lift", primitives=0, seed=0))
