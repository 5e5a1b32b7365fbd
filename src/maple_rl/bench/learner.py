"""`maple-rl bench learner`: updates/s of the optimized hybrid SAC against the fp32 reference, same run.

Sizes are the maple preset's on Lift (obs 21, K 5, P 7, batch 1024, 2 x 256 MLPs). The two learners
are timed in alternating rounds, so a machine shared with other work slows both alike; each timed
update includes sampling its batch from a filled replay buffer. Both run with the same torch
threads (`--threads`, default one); "allocator" says whether tcmalloc was preloaded (the CLI does so
where it is installed, see `maple_rl.cli.main.preload_tcmalloc`).
"""

from __future__ import annotations

import argparse
import statistics
import time

import numpy as np
import torch

from maple_rl.errors import UserError
from maple_rl.learner import HybridSAC, ReplayBuffer, SACConfig, UpdateNoise
from maple_rl.learner.cpu.allocator import loaded_allocator, retain_freed_memory
from maple_rl.learner.cpu.cpuinfo import cpu_info
from maple_rl.learner.cpu.threads import resolve_threads, set_threads
from maple_rl.learner.precision import bf16_supported
from maple_rl.learner.reference import ReferenceHybridSAC
from maple_rl.learner.sac import LOSS_KEYS

OBS_DIM, NUM_PRIMITIVES, PARAM_DIM = 21, 5, 7
REPLAY_SIZE = 20_000
# Updates before timing: oneDNN compiles a kernel the first time it meets a matmul shape
# (docs/performance.md#learner-the-update), and the frozen critics' row split
# (`FusedStackedMLP.frozen_min_with_x_grad`) meets most of its padded sizes in the first few dozen
# updates; an epoch's 1,000 updates pay that once.
WARMUP_UPDATES = 30
ROUND_UPDATES = 5  # updates per learner per alternating round


def resolve_device(name: str) -> torch.device:
    """'cpu', 'cuda' or 'auto' (CUDA when available) as a torch.device."""
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name not in ("cpu", "cuda"):
        raise UserError(f"--device must be cpu, cuda or auto, got {name!r}")
    if name == "cuda" and not torch.cuda.is_available():
        raise UserError("--device cuda: CUDA is not available on this machine (use cpu or auto)")
    return torch.device(name)


def filled_replay(seed: int) -> ReplayBuffer:
    """A replay buffer of random transitions at the benchmark's sizes."""
    rng = np.random.default_rng(seed)
    replay = ReplayBuffer(REPLAY_SIZE, OBS_DIM, PARAM_DIM, seed=seed)
    replay.add(
        rng.normal(size=(REPLAY_SIZE, OBS_DIM)),
        rng.integers(0, NUM_PRIMITIVES, REPLAY_SIZE),
        rng.uniform(-1, 1, (REPLAY_SIZE, PARAM_DIM)),
        rng.normal(size=REPLAY_SIZE) * 3,
        rng.normal(size=(REPLAY_SIZE, OBS_DIM)),
        np.zeros(REPLAY_SIZE),
    )
    return replay


def timed_updates(
    learner, replay: ReplayBuffer, count: int, batch_size: int, device: torch.device
) -> tuple[list[float], float]:
    """(wall seconds per update, CPU seconds of all `count` updates), batch sampling included.

    CPU time (time.process_time) leaves out the time other processes hold the shared cores.
    """
    seconds = []
    cpu_start = time.process_time()
    for _ in range(count):
        start = time.perf_counter()
        learner.update(replay.sample(batch_size, device))
        if device.type == "cuda":
            torch.cuda.synchronize()
        seconds.append(time.perf_counter() - start)
    return seconds, time.process_time() - cpu_start


def run_learner_bench(args: argparse.Namespace) -> dict:
    """Time args.updates updates of HybridSAC and of the fp32 reference; return the numbers."""
    if args.updates < 1:
        raise UserError(f"--updates must be at least 1, got {args.updates}")
    device = resolve_device(args.device)
    torch.manual_seed(args.seed)
    if args.threads < 0:
        raise UserError(f"--threads must be 0 (auto) or a positive count, got {args.threads}")
    # The process settings a training run makes: both learners on the same torch threads (one by
    # default, as the original code was run), glibc keeping freed memory for the updates on the CPU.
    set_threads(resolve_threads(args.threads))
    if device.type == "cpu":
        retain_freed_memory()
    config = SACConfig(precision=args.precision)
    agent = HybridSAC(OBS_DIM, NUM_PRIMITIVES, PARAM_DIM, config, device)
    reference = ReferenceHybridSAC(agent)
    replay = filled_replay(args.seed)

    # Agreement of the two on one batch with shared noise, before either has stepped.
    batch = replay.sample(config.batch_size, device)
    noise = UpdateNoise.sample(config.batch_size, NUM_PRIMITIVES, PARAM_DIM, device, agent.generator)
    ours, theirs = agent.compute_losses(batch, noise), reference.compute_losses(batch, noise)
    loss_rel_diff = max(
        abs(ours[key].item() - theirs[key].item()) / max(abs(theirs[key].item()), 1e-8) for key in LOSS_KEYS
    )

    learners = {"optimized": agent, "reference": reference}
    seconds: dict[str, list[float]] = {name: [] for name in learners}
    cpu_seconds = dict.fromkeys(learners, 0.0)
    for learner in learners.values():
        timed_updates(learner, replay, WARMUP_UPDATES, config.batch_size, device)
    remaining = args.updates
    while remaining > 0:
        count = min(ROUND_UPDATES, remaining)
        for name, learner in learners.items():
            wall, cpu = timed_updates(learner, replay, count, config.batch_size, device)
            seconds[name] += wall
            cpu_seconds[name] += cpu
        remaining -= count

    rate = {name: len(values) / sum(values) for name, values in seconds.items()}
    median_ms = {name: 1000 * statistics.median(values) for name, values in seconds.items()}
    cpu_ms = {name: 1000 * cpu / args.updates for name, cpu in cpu_seconds.items()}
    return {
        "optimized_updates_per_s": round(rate["optimized"], 3),
        "reference_updates_per_s": round(rate["reference"], 3),
        "speedup": round(rate["optimized"] / rate["reference"], 3),
        "optimized_ms_median": round(median_ms["optimized"], 2),
        "reference_ms_median": round(median_ms["reference"], 2),
        "speedup_median": round(median_ms["reference"] / median_ms["optimized"], 3),
        "optimized_cpu_ms": round(cpu_ms["optimized"], 2),
        "reference_cpu_ms": round(cpu_ms["reference"], 2),
        "speedup_cpu": round(cpu_ms["reference"] / cpu_ms["optimized"], 3),
        "precision": "bf16" if agent.bf16 else "fp32",
        "kernels": agent.kernels.name,
        "bf16_hardware": bf16_supported(device),
        "device": str(device),
        **cpu_info(),
        "threads": torch.get_num_threads(),
        "allocator": loaded_allocator(),
        "updates": args.updates,
        "batch_size": config.batch_size,
        "sizes": {"obs_dim": OBS_DIM, "num_primitives": NUM_PRIMITIVES, "param_dim": PARAM_DIM},
        "hidden": [config.hidden_size] * config.num_layers,
        "loss_rel_diff_max": float(f"{loss_rel_diff:.3g}"),
        "seed": args.seed,
    }
