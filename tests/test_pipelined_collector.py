"""Pipelined exploration: a pinned collector process explores while the learner updates."""

import csv
import os
import threading

import numpy as np
import pytest
import torch

import maple_rl
from maple_rl.training import apply_overrides, load_preset, train
from maple_rl.training.checkpoint import load_checkpoint
from maple_rl.training.pipelined_collector import PipelinedCollector, collection_request, pinned_cpus
from maple_rl.training.run_log import MACHINE_COLUMNS
from maple_rl.training.setup import build_agent

PIPELINED_TOY = {
    "env.task": "toy_point",
    "env.affordance_penalty": "2",
    "pipelined_collection": "true",
    "seed": "2",
}


def _rows(run_dir):
    with (run_dir / "progress.csv").open() as f:
        return [{k: v for k, v in row.items() if k not in MACHINE_COLUMNS} for row in csv.DictReader(f)]


def test_pipelined_run_fills_the_replay_and_resumes_bit_for_bit(tmp_path):
    # Epoch 0, then extended to epoch 1: the request for epoch 1 is in the final checkpoint.
    cfg = apply_overrides(load_preset("smoke"), {**PIPELINED_TOY, "epochs": "1"})
    resumed = train(cfg, out=tmp_path / "a")
    train(apply_overrides(cfg, {"epochs": "2"}), resume=resumed)
    straight = train(apply_overrides(cfg, {"epochs": "2"}), out=tmp_path / "b")

    rows = _rows(straight)
    assert rows == _rows(resumed)
    sizes = [int(row["replay/size"]) for row in rows]
    primitives = [int(row["primitives"]) for row in rows]
    # the epoch's exploration transitions reach the replay (all but those the horizon cut)
    added, explored = np.diff([0, *sizes]), np.diff([0, *primitives])
    assert all(0 < a <= e for a, e in zip(added[1:], explored[1:], strict=True)), (added, explored)
    assert all(int(row["expl/episodes"]) > 0 and row["train/q1_loss"] for row in rows)
    a, b = (load_checkpoint(run / "checkpoints" / "latest.pt") for run in (resumed, straight))
    for name in ("task_policy", "param_policy", "q"):
        for key, value in a["agent"][name].items():
            assert torch.equal(value, b["agent"][name][key]), (name, key)
    assert a["pending_collection"]["seed"] == b["pending_collection"]["seed"]


def test_collector_process_is_pinned_reports_errors_and_is_reaped_on_exceptions(capfd):
    cfg = apply_overrides(load_preset("smoke"), PIPELINED_TOY)
    env = maple_rl.make("toy_point", **cfg.env.options())
    obs_dim = env.observation_space.shape[0]
    agent = build_agent(cfg, obs_dim, len(env.primitive_names), env.param_dim, "cpu")
    rng = np.random.default_rng(0)
    own_cpus, cpus = os.sched_getaffinity(0), pinned_cpus()
    threads = torch.get_num_threads()
    torch.set_num_threads(2)
    with pytest.raises(KeyError, match="interrupted"), PipelinedCollector(cfg, None, obs_dim) as collector:
        pid = collector.process.pid
        # A budget of one horizon in primitives holds exactly one whole episode.
        collector.submit(env.horizon, "primitives", collection_request(agent, rng))
        episodes, transitions = collector.result()
        assert not collector.busy()
        assert len(episodes) == 1 and 0 < len(episodes[0].primitives) == len(transitions) <= env.horizon
        obs, k, x, reward, next_obs, terminal = transitions[0]
        assert obs.shape == (obs_dim,) and x.shape == (env.param_dim,) and 0 <= k < len(env.primitive_names)
        if cpus is not None:  # learner on the first allowed CPU, collector on the second
            assert os.sched_getaffinity(0) == {cpus[0]}
            assert os.sched_getaffinity(pid) == {cpus[1]}
            # torch's worker threads were started before the pin: the learner's second thread can use
            # the collector's CPU whenever the collector is idle.
            me = threading.get_native_id()
            others = [int(tid) for tid in os.listdir("/proc/self/task") if int(tid) != me]
            assert any(cpus[1] in os.sched_getaffinity(tid) for tid in others)
        # An error in the collector process arrives as one RuntimeError with its traceback.
        broken = collection_request(agent, rng)
        broken["policy"]["task_policy"] = {}
        collector.submit(env.horizon, "primitives", broken)
        with pytest.raises(RuntimeError, match="collector process failed"):
            collector.result()
        collector.submit(10_000, "primitives", collection_request(agent, rng))
        assert collector.busy()
        raise KeyError("interrupted")  # the trainer fails while a collection is in flight
    torch.set_num_threads(threads)
    assert not collector.process.is_alive() and collector.process.exitcode is not None
    with pytest.raises(ChildProcessError):  # reaped: no zombie left
        os.waitpid(pid, os.WNOHANG)
    assert os.sched_getaffinity(0) == own_cpus
    # Stopped mid-handshake, the collector leaves no stray traceback (the request travels by value).
    assert "Traceback" not in capfd.readouterr().err
