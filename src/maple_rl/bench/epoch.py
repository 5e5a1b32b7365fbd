"""`maple-rl bench epoch`: one `maple`-preset training epoch, synchronous and pipelined, with peak RSS.

Each mode runs `maple_rl.training.train` (the real Collector, HybridSAC and ReplayBuffer) in a fresh
process, so each peak resident size is its own. The replay is filled by a short warm-up of 2,000
low-level steps instead of the preset's 30,000: an update's cost does not depend on how full the
replay is. Then one epoch as the preset runs it: 3,000 deterministic evaluation steps, 3,000
exploration steps, 1,000 gradient steps at batch 1024 (`--scale` multiplies every budget).
The preset evaluates only every 10th epoch, so `epoch_s` is its mean epoch (exploration + updates +
a tenth of the evaluation); `evaluating_epoch_s` is an epoch that evaluates.

- sync: the epoch right after warm-up.
- pipelined (`pipelined_collection`): epoch 1 of 3, the steady state: its exploration data was collected
  during epoch 0's updates and its own updates overlap epoch 2's exploration.

Peak RSS (resource.getrusage) of the trainer process with the preset's 1e6-transition replay, which
numpy maps lazily, and again after every page of a 1e6 replay has been touched and the full replay
saved in a checkpoint, as a run saves it after every epoch (the full-replay bound), with the time
that save took (`full_1e6_replay_save_s`: what each epoch of a run whose replay is full adds to
`epoch_s`, which leaves checkpoints out); in pipelined mode also the collector process's peak.
"""

from __future__ import annotations

import argparse
import csv
import multiprocessing
import resource
import tempfile
import time
import traceback
from pathlib import Path

import numpy as np

from maple_rl.errors import UserError
from maple_rl.learner import ReplayBuffer
from maple_rl.learner.cpu.allocator import loaded_allocator
from maple_rl.learner.cpu.cpuinfo import cpu_info
from maple_rl.learner.cpu.threads import resolve_threads
from maple_rl.training.checkpoint import load_checkpoint, save_checkpoint
from maple_rl.training.config import apply_overrides, load_preset

WARMUP_STEPS = 2_000  # fills the replay; the preset's 30,000 would only change how long that takes
FULL_REPLAY = 1_000_000
FILL_CHUNK = 10_000  # transitions per add while filling it


def run_epoch_bench(args: argparse.Namespace) -> dict:
    """Time one maple-preset epoch synchronously and pipelined, each in a fresh process."""
    scale = float(getattr(args, "scale", 1.0))
    if not 0.0 < scale <= 1.0:
        raise UserError(f"--scale must be in (0, 1], got {scale}")
    settings = {"task": args.task, "device": args.device, "precision": args.precision, "seed": args.seed}
    sync = _in_fresh_process(settings, scale, False)
    # The sync run filled the kernel cache (training.kernel_cache) if it was cold, so the pipelined
    # run starts no kernel child: RUSAGE_CHILDREN then holds its collector alone.
    pipelined = _in_fresh_process(settings, scale, True)
    speedup = round(sync["epoch_s"] / pipelined["epoch_s"], 3)
    return {**sync, "pipelined": pipelined, "speedup": speedup, **cpu_info()}


def measure_epoch(settings: dict, scale: float, pipelined: bool) -> dict:
    """Train warm-up plus the measured epoch in this process; its timings and peak RSS."""
    preset = load_preset("maple")
    episode = preset.env.horizon  # a scaled budget still holds one whole episode (the collector's rule)
    overrides = {
        "env.task": settings["task"],
        "device": settings["device"],
        "sac.precision": settings["precision"],
        "seed": settings["seed"],
        "pipelined_collection": pipelined,
        "warmup_steps": max(round(WARMUP_STEPS * scale), episode),
        "expl_steps_per_epoch": max(round(3_000 * scale), episode),
        "updates_per_epoch": round(1_000 * scale),
        "eval_steps": max(round(3_000 * scale), episode),
        "eval_every": 1,
        "epochs": 3 if pipelined else 1,
        "checkpoint_every": 1_000,
        "save_replay": False,
    }
    cfg = apply_overrides(preset, overrides)
    from maple_rl.training.trainer import train  # after the settings are validated: imports the sim

    with tempfile.TemporaryDirectory() as out:
        run_dir = train(cfg, out=out)
        with (Path(run_dir) / "progress.csv").open() as f:
            row = list(csv.DictReader(f))[1 if pipelined else 0]
        obs_dim, param_dim = _replay_dims(run_dir)
    phases = {key: round(float(row[f"time/{key}"]), 3) for key in ("explore_s", "train_s", "eval_s")}
    # The preset evaluates every eval_every-th epoch: its mean epoch carries 1/eval_every of one evaluation.
    mean_epoch_s = phases["explore_s"] + phases["train_s"] + phases["eval_s"] / preset.eval_every
    result = {
        "epoch_s": round(mean_epoch_s, 3),
        **phases,
        "eval_every": preset.eval_every,
        "evaluating_epoch_s": round(sum(phases.values()), 3),
        "peak_rss_mb": _peak_rss_mb(),
        "threads": resolve_threads(cfg.torch_threads),
        "allocator": loaded_allocator(),
    }
    if pipelined:
        result["collector_peak_rss_mb"] = _peak_rss_mb(resource.RUSAGE_CHILDREN)
    else:
        full = ReplayBuffer(FULL_REPLAY, obs_dim, param_dim)
        obs, x = np.zeros((FILL_CHUNK, obs_dim)), np.zeros((FILL_CHUNK, param_dim))
        scalars = np.zeros(FILL_CHUNK)
        for _ in range(FULL_REPLAY // FILL_CHUNK):  # writing maps every page
            full.add(obs, scalars, x, scalars, obs, scalars)
        with tempfile.TemporaryDirectory() as out:  # saved as a run saves its replay after every epoch
            start = time.perf_counter()
            save_checkpoint(Path(out) / "latest.pt", {"replay": full.state_dict()})
            result["full_1e6_replay_save_s"] = round(time.perf_counter() - start, 3)
        result["peak_rss_full_1e6_replay_mb"] = _peak_rss_mb()
    result.update(updates=cfg.updates_per_epoch, replay_size=int(row["replay/size"]), scale=scale)
    return result


def _in_fresh_process(settings: dict, scale: float, pipelined: bool) -> dict:
    """measure_epoch in a new interpreter (not a daemon: the pipelined mode starts its own child)."""
    context = multiprocessing.get_context("spawn")
    receiver, sender = context.Pipe(duplex=False)
    process = context.Process(target=_measure_into, args=(sender, settings, scale, pipelined))
    process.start()
    sender.close()
    try:
        kind, payload = receiver.recv()
    except EOFError:
        kind, payload = "error", f"the benchmark process died (exit code {process.exitcode})"
    finally:
        process.join()
    if kind == "error":
        raise RuntimeError(payload)
    return payload


def _measure_into(sender, settings: dict, scale: float, pipelined: bool) -> None:
    try:
        sender.send(("result", measure_epoch(settings, scale, pipelined)))
    except Exception:
        sender.send(("error", traceback.format_exc()))


def _replay_dims(run_dir: Path) -> tuple[int, int]:
    obs_dim, _, param_dim = load_checkpoint(Path(run_dir) / "checkpoints" / "latest.pt")["dims"]
    return int(obs_dim), int(param_dim)


def _peak_rss_mb(who: int = resource.RUSAGE_SELF) -> float:
    return round(resource.getrusage(who).ru_maxrss / 1024, 1)  # Linux reports kilobytes
