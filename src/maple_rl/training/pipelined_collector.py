"""Pipelined exploration: a collector process on its own CPU explores while the learner updates.

With `TrainConfig.pipelined_collection`, a child process (multiprocessing "spawn") builds its own env and a
CPU copy of the policy and runs the exploration of epoch N+1 while the trainer runs epoch N's gradient
steps. On small VMs the kernel can pack unpinned busy processes onto one vCPU
(docs/performance.md#threads-and-the-allocator), so the trainer pins itself to its first allowed CPU
and the collector to the second (when two are allowed).

What changes against the synchronous loop (the original code's order):
- The exploration data of epoch N+1 is collected by the policy as it was after epoch N-1's updates
  (the synchronous loop uses the policy after epoch N's updates): the behaviour policy lags one epoch.
  Epochs 0 and 1 both explore with the policy at the end of warm-up. Evaluation and updates are
  unchanged (evaluation runs in the trainer with the current policy).
- Epoch N+1's transitions enter the replay at the start of epoch N+1's exploration phase, as before,
  so epoch N+1's updates see them and epoch N's do not.
- Each collection is seeded from the trainer's Generator (one draw per epoch, when it is requested);
  episode reset seeds and the policy's sampling noise come from that seed, not from the learner's
  torch Generator. A pipelined run is therefore not equal to the same run in the synchronous loop.

Exactness: a collection's outcome is a function of (policy weights, seed, config) only, and the
request for the next epoch (weights + seed) is part of each restore point and checkpoint
(`pending_collection`). Resuming a pipelined run therefore continues bit-for-bit on CPU, as the
synchronous mode does, also when a finished run is extended with more epochs.
"""

from __future__ import annotations

import contextlib
import multiprocessing
import multiprocessing.connection
import os
import pickle
import signal
import traceback
from typing import Any

import numpy as np
import torch

from maple_rl.learner.cpu.threads import start_intra_op_workers
from maple_rl.prior import PriorKnowledge
from maple_rl.training.checkpoint import POLICY_NETWORKS
from maple_rl.training.collector import Collector, EpisodeStats, Replay
from maple_rl.training.config import TrainConfig
from maple_rl.training.run_log import resident_mb
from maple_rl.training.setup import build_agent, build_env

SHUTDOWN_TIMEOUT_S = 10.0


def pinned_cpus() -> tuple[int, int] | None:
    """(learner CPU, collector CPU) from this process's allowed CPUs; None with fewer than two."""
    allowed = sorted(os.sched_getaffinity(0))
    return (allowed[0], allowed[1]) if len(allowed) >= 2 else None


def collection_request(agent: Any, rng: np.random.Generator) -> dict[str, Any]:
    """One epoch's exploration: CPU copies of the policy weights and a seed drawn from `rng`."""
    policy = {
        name: {key: value.detach().cpu().clone() for key, value in getattr(agent, name).state_dict().items()}
        for name in POLICY_NETWORKS
    }
    return {"policy": policy, "seed": int(rng.integers(2**63))}


class _TransitionList:
    """Replay stand-in of the collector process: keeps the transitions to send back."""

    def __init__(self) -> None:
        self.rows: list[tuple] = []

    def add(self, obs, k, x, reward, next_obs, terminal) -> None:
        """Keep one transition."""
        self.rows.append((obs, k, x, reward, next_obs, terminal))


def _collector_main(
    conn: multiprocessing.connection.Connection,
    cfg: TrainConfig,
    prior: PriorKnowledge | None,
    obs_dim: int,
    cpu: int | None,
) -> None:
    """The collector process: build env and policy, then serve (budget, unit, request) messages."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)  # Ctrl-C is the trainer's; it shuts this process down
    if cpu is not None:
        os.sched_setaffinity(0, {cpu})
    try:
        env = build_env(cfg)
        agent = build_agent(cfg, obs_dim, len(env.primitive_names), env.param_dim, "cpu")
        torch.set_num_threads(1)  # one pinned CPU
    except Exception:
        conn.send(("error", traceback.format_exc()))
        return
    while True:
        try:
            message = pickle.loads(conn.recv_bytes())
        except (EOFError, ConnectionError):  # the trainer is gone
            return
        if message is None:
            return
        budget, unit, request = message
        try:
            for name in POLICY_NETWORKS:
                getattr(agent, name).load_state_dict(request["policy"][name])
            rng = np.random.default_rng(request["seed"])
            agent.generator.manual_seed(int(rng.integers(2**62)))
            transitions = _TransitionList()
            episodes = Collector(env, agent, rng, prior, cfg.prior).collect(budget, unit, False, transitions)
            reply = ("result", (episodes, transitions.rows))
        except Exception:
            reply = ("error", traceback.format_exc())
        try:
            conn.send(reply)
        except ConnectionError:  # the trainer stopped waiting (it failed or was stopped): nothing to report
            return


class PipelinedCollector:
    """A collector process pinned to its own CPU, with at most one collection in flight."""

    def __init__(self, cfg: TrainConfig, prior: PriorKnowledge | None, obs_dim: int) -> None:
        context = multiprocessing.get_context("spawn")  # a fresh interpreter: no forked torch/MuJoCo state
        cpus = pinned_cpus()
        self.learner_affinity = os.sched_getaffinity(0)
        self.conn, child_conn = context.Pipe()
        self.process = context.Process(
            target=_collector_main,
            args=(child_conn, cfg, prior, obs_dim, None if cpus is None else cpus[1]),
            name="maple-rl-collector",
            daemon=True,  # never outlives the trainer
        )
        self.process.start()
        child_conn.close()
        if cpus is not None:
            start_intra_op_workers()  # before the pin, which new threads would inherit
            os.sched_setaffinity(0, {cpus[0]})
        self.in_flight = False
        self.closed = False

    def submit(self, budget: int, unit: str, request: dict[str, Any]) -> None:
        """Start one exploration of `budget` (in `unit`) with the request's weights and seed."""
        if self.in_flight:
            raise RuntimeError("a collection is already in flight: take its result first")
        try:
            self._send((budget, unit, request))
        except OSError:
            self.process.join(SHUTDOWN_TIMEOUT_S)
            raise RuntimeError(
                f"the collector process died (exit code {self.process.exitcode}); a script that trains "
                "with pipelined_collection must run as a file with an `if __name__ == '__main__':` guard"
            ) from None
        self.in_flight = True

    def _send(self, message: tuple | None) -> None:
        # By value, with plain pickle: Connection.send would pass the weights' storage as file
        # descriptors that the collector fetches over a socket, a handshake that prints a stray
        # traceback in the trainer when the collector is stopped in the middle of it.
        self.conn.send_bytes(pickle.dumps(message, protocol=pickle.HIGHEST_PROTOCOL))

    def busy(self) -> bool:
        """Whether a collection is in flight and not finished yet."""
        return self.in_flight and not self.conn.poll()

    def result(self) -> tuple[list[EpisodeStats], list[tuple]]:
        """(episodes, transitions) of the collection in flight, waiting for it."""
        if not self.in_flight:
            raise RuntimeError("no collection in flight: submit one first")
        while not self.conn.poll(1.0):
            if not self.process.is_alive():
                raise RuntimeError(f"the collector process died (exit code {self.process.exitcode})")
        kind, payload = self.conn.recv()
        self.in_flight = False
        if kind == "error":
            raise RuntimeError(f"the collector process failed:\n{payload}")
        return payload

    def close(self) -> None:
        """Stop the process (at once if it is mid-collection), reap it, restore the learner's CPUs."""
        if self.closed:
            return
        self.closed = True
        if not self.in_flight and self.process.is_alive():
            with contextlib.suppress(OSError):  # the process may have ended already
                self._send(None)
            self.process.join(SHUTDOWN_TIMEOUT_S)
        for stop in (self.process.terminate, self.process.kill):
            if self.process.is_alive():
                stop()
                self.process.join(SHUTDOWN_TIMEOUT_S)
        self.process.join()
        self.conn.close()
        os.sched_setaffinity(0, self.learner_affinity)

    def __enter__(self) -> PipelinedCollector:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()


class PipelinedExploration:
    """The trainer's exploration phase when pipelined: epoch N+1 is collected during epoch N's updates."""

    def __init__(self, cfg: TrainConfig, prior: PriorKnowledge | None, obs_dim: int) -> None:
        self.cfg, self.prior, self.obs_dim = cfg, prior, obs_dim
        self.collector: PipelinedCollector | None = None
        self.pending: dict[str, Any] | None = None  # the next epoch's request (checkpointed)
        self.sent = False  # whether `pending` is in flight

    def start(self) -> None:
        """Start the collector process (its start-up then overlaps the warm-up)."""
        if self.collector is None:
            self.collector = PipelinedCollector(self.cfg, self.prior, self.obs_dim)

    def explore(self, agent: Any, rng: np.random.Generator, replay: Replay, more_epochs: bool) -> list:
        """This epoch's episodes, their transitions added to `replay`; then the next epoch's request."""
        self.start()
        if self.pending is None:  # a run's first epoch: nothing was collected ahead
            self.pending = collection_request(agent, rng)
        if not self.sent:
            self.collector.submit(self.cfg.expl_steps_per_epoch, self.cfg.budget_unit, self.pending)
        episodes, transitions = self.collector.result()
        for row in transitions:
            replay.add(*row)
        # The weights before this epoch's updates explore the next epoch; the request is made even after
        # the last epoch (and checkpointed), so extending a finished run stays exact.
        self.pending = collection_request(agent, rng)
        self.sent = more_epochs
        if more_epochs:
            self.collector.submit(self.cfg.expl_steps_per_epoch, self.cfg.budget_unit, self.pending)
        return episodes

    def resident_mb(self) -> float | None:
        """The collector process's resident memory in MB (None before it starts)."""
        return None if self.collector is None else resident_mb(self.collector.process.pid)

    def collecting(self) -> bool:
        """Whether the collector process is exploring right now (its CPU is taken)."""
        return self.collector is not None and self.collector.busy()

    def close(self) -> None:
        """Shut the collector process down."""
        if self.collector is not None:
            self.collector.close()
            self.collector = None
        self.sent = False
