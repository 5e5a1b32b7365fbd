"""`maple-rl bench learner`: the numbers come back and the two learners agree on the losses."""

import argparse

import pytest

from maple_rl.bench import learner as learner_bench
from maple_rl.bench.learner import run_learner_bench


def test_learner_bench_reports_rates_for_both_learners(monkeypatch):
    monkeypatch.setattr(learner_bench, "WARMUP_UPDATES", 1)  # keep the test to a few seconds
    result = run_learner_bench(_args(threads=2))
    assert result["threads"] == 2
    assert result["optimized_updates_per_s"] > 0 and result["reference_updates_per_s"] > 0
    expected = result["optimized_updates_per_s"] / result["reference_updates_per_s"]
    assert result["speedup"] == pytest.approx(expected, rel=1e-2)
    assert result["optimized_cpu_ms"] > 0 and result["reference_cpu_ms"] > 0
    assert result["speedup_cpu"] == pytest.approx(
        result["reference_cpu_ms"] / result["optimized_cpu_ms"], rel=1e-2
    )
    assert result["precision"] in ("bf16", "fp32") and result["device"] == "cpu"
    assert result["loss_rel_diff_max"] < 5e-4


def test_learner_bench_rejects_bad_arguments():
    with pytest.raises(ValueError, match="--device"):
        run_learner_bench(_args(device="tpu"))
    with pytest.raises(ValueError, match="--updates"):
        run_learner_bench(_args(updates=0))
    with pytest.raises(ValueError, match="--threads"):
        run_learner_bench(_args(threads=-1))


def _args(**changes) -> argparse.Namespace:
    return argparse.Namespace(
        **{
            "device": "cpu",
            "precision": "auto",
            "updates": 2,
            "seed": 0,
            "json": True,
            "threads": 1,
            **changes,
        }
    )
