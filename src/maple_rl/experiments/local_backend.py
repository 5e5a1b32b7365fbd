"""The local sweep backend: runs one after another, or in N processes each pinned to its own CPU.

Pinning matters on small machines: the kernel packs unpinned busy processes onto one vCPU, so
unpinned workers share a CPU while another idles (docs/performance.md#threads-and-the-allocator).
Each run gets a fresh process, so one run's simulator and allocator state never leaks into the next.
"""

from __future__ import annotations

import multiprocessing
import os
from multiprocessing.connection import wait
from pathlib import Path

from maple_rl.errors import UserError
from maple_rl.experiments.manifest import RunEntry, read_manifest, set_state
from maple_rl.experiments.runner import RunFn, execute_run


def available_cpus() -> list[int]:
    """CPU ids this process may run on."""
    return sorted(os.sched_getaffinity(0))


def run_locally(runs: list[RunEntry], sweep_dir: Path, preset: str, run_fn: RunFn, workers: int) -> None:
    """Run `runs` in this process (workers=1) or in `workers` pinned processes."""
    if workers == 1:
        for run in runs:
            execute_run(sweep_dir, run, preset, run_fn)
        return
    cpus = available_cpus()
    if workers > len(cpus):
        raise UserError(f"--workers {workers} exceeds the {len(cpus)} CPUs this process may use")
    _run_pinned(runs, sweep_dir, preset, run_fn, cpus[:workers])


def _pinned_worker(cpu: int, sweep_dir: Path, run: RunEntry, preset: str, run_fn: RunFn) -> None:
    os.sched_setaffinity(0, {cpu})
    # One CPU: keep BLAS/OpenMP pools from starting threads that would fight over it.
    os.environ["OMP_NUM_THREADS"] = "1"
    os.environ["MKL_NUM_THREADS"] = "1"
    execute_run(sweep_dir, run, preset, run_fn)


def _run_pinned(runs: list[RunEntry], sweep_dir: Path, preset: str, run_fn: RunFn, cpus: list[int]) -> None:
    # spawn, not fork: the parent may hold torch/OpenMP threads, which fork does not copy safely.
    context = multiprocessing.get_context("spawn")
    queue = list(runs)
    free_cpus = list(cpus)
    active: dict[int, tuple[multiprocessing.process.BaseProcess, int, RunEntry]] = {}
    try:
        while queue or active:
            while queue and free_cpus:
                run, cpu = queue.pop(0), free_cpus.pop(0)
                process = context.Process(
                    target=_pinned_worker, args=(cpu, sweep_dir, run, preset, run_fn), name=run.name
                )
                process.start()
                active[process.sentinel] = (process, cpu, run)
            for sentinel in wait(list(active)):
                process, cpu, run = active.pop(sentinel)
                process.join()
                free_cpus.append(cpu)
                if process.exitcode != 0:
                    _mark_crashed(sweep_dir, run, process.exitcode)
    finally:
        # On Ctrl-C the children get the signal too; wait for them so their state stays 'running'
        # (resumed next time) rather than leaving orphans.
        for process, _, _ in active.values():
            process.join()


def _mark_crashed(sweep_dir: Path, run: RunEntry, exitcode: int | None) -> None:
    # A worker that died (segfault, out of memory) never wrote its own failure.
    if read_manifest(sweep_dir).by_name()[run.name].state == "running":
        set_state(sweep_dir, run.name, "failed", error=f"worker process exited with code {exitcode}")
