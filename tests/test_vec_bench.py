"""`maple-rl bench vec`: one env and async sub-envs execute the same number of primitives."""

import argparse

import pytest

from maple_rl.bench import vec as vec_bench
from maple_rl.bench.vec import run_vec_bench


def test_vec_bench_counts_the_primitives_both_sides_execute(monkeypatch):
    monkeypatch.setattr(vec_bench, "WARMUP_STEPS", 1)  # keep the test to a few seconds
    result = run_vec_bench(argparse.Namespace(task="lift", envs=2, primitives=4, seed=0))
    single, vector = result["single"], result["async"]
    assert single["envs"] == 1 and vector["envs"] == 2
    assert single["primitives"] == vector["primitives"] == 4  # no episode ends within 4 primitives
    assert result["speedup"] == pytest.approx(vector["primitives_per_s"] / single["primitives_per_s"])
    assert result["cpu"] and result["cpu_count"] >= 1


def test_vec_bench_rejects_tasks_without_a_gym_id_and_too_few_envs():
    with pytest.raises(ValueError, match="no gymnasium id"):
        run_vec_bench(argparse.Namespace(task="toy_point", envs=2, primitives=4, seed=0))
    with pytest.raises(ValueError, match="--envs"):
        run_vec_bench(argparse.Namespace(task="lift", envs=1, primitives=4, seed=0))
