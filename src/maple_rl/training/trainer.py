"""The training loop: warm-up, then per epoch evaluate / explore / update, log, checkpoint; exact resume.

Order per epoch (as the original rlkit loop): set the entropy-target epoch, evaluate deterministically
on epochs divisible by `eval_every` (epoch 0 included), explore with the stochastic policy into the
replay buffer, run `updates_per_epoch` gradient steps, write one progress.csv row.

A run is reproducible from its seed: the trainer's numpy Generator draws every episode's reset seed,
the learner has its own torch Generator, the replay its own numpy one; all of them, the networks,
optimizer and counters go into checkpoints, so `train(resume=RUN)` continues bit-for-bit (on CPU).
After every epoch the trainer keeps a restore point (a copy of that state, plus the replay rows the
next epoch overwrites), so Ctrl-C saves the last completed epoch, not a half-finished one.
"""

from __future__ import annotations

import copy
import dataclasses
import json
import os
import random
import sys
import time
from datetime import datetime
from pathlib import Path
from typing import Any

import numpy as np
import torch
from tqdm import tqdm

from maple_rl.errors import UserError
from maple_rl.learner import ReplayBuffer
from maple_rl.learner.cpu.cpuinfo import cpu_info
from maple_rl.learner.cpu.threads import resolve_threads, set_threads
from maple_rl.learner.precision import use_bf16
from maple_rl.learner.thread_invariance import update_is_thread_invariant
from maple_rl.training.checkpoint import find_checkpoint, load_checkpoint, save_checkpoint
from maple_rl.training.collector import Collector, agent_obs_dim, build_prior, shaping_mean, summarize
from maple_rl.training.config import TrainConfig, load_preset
from maple_rl.training.interrupts import deferred_interrupts
from maple_rl.training.kernel_cache import fill_kernel_cache
from maple_rl.training.pipelined_collector import PipelinedExploration
from maple_rl.training.run_log import TRAIN_COLUMNS, RunLog, resident_mb
from maple_rl.training.setup import build_agent, build_env, read_run_config, resolve_device
from maple_rl.version import __version__

# Fields a resumed run may change: they do not alter what the run computes.
RESUMABLE_CHANGES = (
    "epochs",
    "device",
    "torch_threads",
    "checkpoint_every",
    "save_replay",
    "stop_success",
    "stop_evals",
)


def train(
    cfg: TrainConfig | None = None, out: str | Path = "runs/", resume: str | Path | None = None
) -> Path:
    """Train a run (or continue `resume`, a run directory) and return its run directory."""
    if resume is not None:
        run_dir = Path(resume)
        cfg = _resumed_config(read_run_config(run_dir), cfg)
        state = load_checkpoint(find_checkpoint(run_dir))
        if state.get("policy_only"):
            raise UserError(
                f"{run_dir} holds an exported policy only (maple-rl export); resume the run it came from"
            )
    else:
        cfg = cfg if cfg is not None else load_preset("maple")
    # Input errors before anything is written: a refused run leaves no run directory behind.
    if cfg.preset == "thesis_prior" and not cfg.prior.enabled:
        raise UserError(
            "preset thesis_prior needs prior knowledge: give --prior, --prior-file or --prior-gestures"
        )
    use_bf16(cfg.sac.precision, torch.device(resolve_device(cfg.device)))  # bf16 without the hardware
    fill_kernel_cache(cfg)  # first run of a configuration: compile its kernels in a child process
    if resume is None:
        run_dir = _new_run_dir(Path(out), cfg)
        state = None
    _write_config(run_dir, cfg)
    trainer = Trainer(cfg, run_dir, state)
    del state  # restored into the trainer: the checkpoint's replay rows need not stay mapped for the run
    trainer.run()
    return run_dir


class Trainer:
    """One run's live objects: env, agent, replay, collector, logs, counters and RNGs."""

    def __init__(self, cfg: TrainConfig, run_dir: Path, state: dict[str, Any] | None = None) -> None:
        self.cfg, self.run_dir = cfg, run_dir
        self.threads = resolve_threads(cfg.torch_threads)
        set_threads(self.threads)
        random.seed(cfg.seed)
        torch.manual_seed(cfg.seed)
        self.rng = np.random.default_rng(cfg.seed)
        self.device = resolve_device(cfg.device)
        self.env = build_env(cfg)
        self.primitive_names = list(self.env.primitive_names)
        self.prior = build_prior(cfg.prior, self.primitive_names)
        obs_dim = agent_obs_dim(self.env, self.prior, cfg.prior)
        self.agent = build_agent(cfg, obs_dim, len(self.primitive_names), self.env.param_dim, self.device)
        self.replay = ReplayBuffer(cfg.replay_size, obs_dim, self.env.param_dim, seed=cfg.seed)
        self.journal = _ReplayJournal(self.replay)
        self.collector = Collector(self.env, self.agent, self.rng, self.prior, cfg.prior)
        self._check_budgets()
        self.pipeline = PipelinedExploration(cfg, self.prior, obs_dim) if cfg.pipelined_collection else None
        self.threads_while_collecting = self._threads_while_collecting()
        self.counters = {"env_steps": 0, "primitives": 0, "updates": 0, "wall_time_s": 0.0}
        self.epoch = -1  # last completed epoch; -1 once warm-up is done
        self.dims = (obs_dim, len(self.primitive_names), self.env.param_dim)
        self.restore_point: dict[str, Any] | None = None
        if state is not None:
            self._load_state(state)
        self.log = RunLog(run_dir, self.primitive_names, None if state is None else self.epoch)
        self.warmed_up = state is not None
        if state is not None:
            self._mark_restore_point()

    # ------------------------------------------------------------------ loop
    def run(self) -> None:
        """Warm up (new runs), then train the remaining epochs; Ctrl-C saves the last completed epoch."""
        self.clock_start = time.perf_counter() - self.counters["wall_time_s"]
        bar = tqdm(
            total=self.cfg.epochs, initial=self.epoch + 1, unit="epoch", disable=None, dynamic_ncols=True
        )
        try:
            if self.pipeline is not None:
                self.pipeline.start()
            if not self.warmed_up:
                self._warm_up()
                self._mark_restore_point()
            for epoch in range(self.epoch + 1, self.cfg.epochs):
                if self._stop_reached():
                    bar.write(f"stopped early: {self._stop_reason()}", file=sys.stderr)
                    break
                row, stage_names = self._run_epoch(epoch)
                with deferred_interrupts():  # the row, the restore point and latest.pt: all or none
                    self.log.write_row(row, stage_names)
                    self.epoch = epoch
                    self._mark_restore_point()
                    # latest.pt after every epoch, so a crash loses at most the epoch in progress;
                    # a numbered snapshot (without the replay) every checkpoint_every epochs.
                    last = epoch == self.cfg.epochs - 1 or self._stop_reached()
                    self._save(
                        self.restore_point, keep_epoch=(epoch + 1) % self.cfg.checkpoint_every == 0 or last
                    )
                fields = _bar_fields(row, self.cfg.updates_per_epoch)
                bar.update(1)
                bar.set_postfix(fields, refresh=False)
                if bar.disable:  # no terminal (a log file, a cluster job): one line per epoch instead
                    summary = " ".join(f"{key}={value}" for key, value in fields.items())
                    print(f"epoch {epoch}: {summary}", file=sys.stderr, flush=True)
        except KeyboardInterrupt:
            self._save_interrupted(bar)
            raise
        finally:
            if self.pipeline is not None:
                self.pipeline.close()
            bar.close()
            self.log.close()

    def _warm_up(self) -> None:
        # The original code warms up with the initial (untrained) policy, not uniform random actions.
        cfg = self.cfg
        with tqdm(
            total=cfg.warmup_steps, desc="warm-up", unit=cfg.budget_unit, disable=None, leave=False
        ) as bar:
            episodes = self.collector.collect(
                cfg.warmup_steps, cfg.budget_unit, False, self.journal, bar.update
            )
        self._count(episodes)

    def _run_epoch(self, epoch: int) -> tuple[dict[str, Any], list[str]]:
        cfg = self.cfg
        self.agent.set_epoch(epoch)
        row: dict[str, Any] = {"epoch": epoch}
        t0 = time.perf_counter()
        eval_episodes = []
        if epoch % cfg.eval_every == 0 and cfg.eval_steps > 0:
            eval_episodes = self.collector.collect(cfg.eval_steps, cfg.budget_unit, True)
            self.log.write_eval_episodes(epoch, [e.to_json() for e in eval_episodes])
            row.update(summarize(eval_episodes, self.primitive_names, "eval"))
            reached = self.cfg.stop_success > 0 and row["eval/success_rate"] >= self.cfg.stop_success
            self.counters["eval_streak"] = self.counters.get("eval_streak", 0) + 1 if reached else 0
        t1 = time.perf_counter()
        if self.pipeline is None:
            expl_episodes = self.collector.collect(
                cfg.expl_steps_per_epoch, cfg.budget_unit, False, self.journal
            )
        else:
            more = epoch + 1 < cfg.epochs
            expl_episodes = self.pipeline.explore(self.agent, self.rng, self.journal, more)
        self._count(expl_episodes)
        row.update(summarize(expl_episodes, self.primitive_names, "expl"))
        row["prior/shaping_mean"] = shaping_mean(expl_episodes)
        t2 = time.perf_counter()
        row.update(self._train_updates())
        t3 = time.perf_counter()
        row.update(
            {
                "env_steps": self.counters["env_steps"],
                "primitives": self.counters["primitives"],
                "replay/size": len(self.replay),
                "time/eval_s": t1 - t0,
                "time/explore_s": t2 - t1,
                "time/train_s": t3 - t2,
                "mem/rss_mb": resident_mb(),
                "mem/collector_rss_mb": None if self.pipeline is None else self.pipeline.resident_mb(),
            }
        )
        self.counters["wall_time_s"] = row["wall_time_s"] = time.perf_counter() - self.clock_start
        stage_names = (
            list((expl_episodes or eval_episodes)[0].stage_success) if expl_episodes or eval_episodes else []
        )
        return row, stage_names

    def _stop_reached(self) -> bool:
        """Whether the last `stop_evals` evaluations all reached `stop_success`."""
        return self.cfg.stop_success > 0 and self.counters.get("eval_streak", 0) >= self.cfg.stop_evals

    def _stop_reason(self) -> str:
        return (
            f"{self.cfg.stop_evals} consecutive evaluations reached success {self.cfg.stop_success:.0%} "
            f"(epoch {self.epoch}); continue with --resume {self.run_dir} --stop_success 0"
        )

    def _check_budgets(self) -> None:
        """A budget that cannot hold one whole episode would collect nothing (no episode is cut short)."""
        episode = self.collector.episode_limit(self.cfg.budget_unit)
        for name in ("warmup_steps", "expl_steps_per_epoch", "eval_steps"):
            budget = getattr(self.cfg, name)
            if 0 < budget < episode:
                raise UserError(
                    f"{name} {budget} is shorter than one episode (env.horizon {self.cfg.env.horizon} "
                    f"{self.cfg.env.horizon_unit}): no episode would run; give 0 or at least {episode}"
                )

    def _threads_while_collecting(self) -> int:
        """The learner's threads while the collector process explores (pipelined mode on the CPU).

        Where the learner's threads and the collector need more CPUs than there are, the learner gives
        one up while the collector runs and takes it back when the collection is done, but only if its
        update is bit-identical at both thread counts (checked here): a run must not depend on timing.
        """
        if self.pipeline is None or self.agent.device.type != "cpu":
            return self.threads
        fewer = max(1, min(self.threads, len(os.sched_getaffinity(0)) - 1))
        if fewer == self.threads or not update_is_thread_invariant(self.agent, (self.threads, fewer)):
            return self.threads
        return fewer

    def _train_updates(self) -> dict[str, float]:
        if len(self.replay) == 0 or self.cfg.updates_per_epoch == 0:
            return {}
        sums: dict[str, float] = {}
        for _ in range(self.cfg.updates_per_epoch):
            if self.threads_while_collecting != self.threads:
                set_threads(self.threads_while_collecting if self.pipeline.collecting() else self.threads)
            stats = self.agent.update(self.replay.sample(self.cfg.sac.batch_size, self.device))
            for key, value in stats.items():
                sums[key] = sums.get(key, 0.0) + value
        set_threads(self.threads)
        self.counters["updates"] += self.cfg.updates_per_epoch
        means = {f"train/{key}": total / self.cfg.updates_per_epoch for key, total in sums.items()}
        return {key: value for key, value in means.items() if key in TRAIN_COLUMNS}

    def _count(self, episodes: list) -> None:
        self.counters["env_steps"] += sum(e.low_level_steps for e in episodes)
        self.counters["primitives"] += sum(len(e.primitives) for e in episodes)

    # ------------------------------------------------------------------ state
    def _mark_restore_point(self) -> None:
        self.restore_point = {
            "epoch": self.epoch,
            "counters": dict(self.counters),
            "agent": copy.deepcopy(self.agent.state_dict()),
            "rng": _rng_states(self.rng),
        }
        if self.pipeline is not None:
            self.restore_point["pending_collection"] = copy.deepcopy(self.pipeline.pending)
        self.journal.mark()

    def _save(self, restore_point: dict[str, Any], keep_epoch: bool) -> None:
        state = {
            **restore_point,
            "dims": self.dims,
            "replay": self.replay.state_dict() if self.cfg.save_replay else None,
            "config": dataclasses.asdict(self.cfg),
        }
        checkpoints = self.run_dir / "checkpoints"
        save_checkpoint(checkpoints / "latest.pt", state)
        if keep_epoch:
            snapshot = {**state, "replay": None}
            save_checkpoint(checkpoints / f"epoch_{restore_point['epoch']:05d}.pt", snapshot)

    def _save_interrupted(self, bar: tqdm) -> None:
        if self.restore_point is None:
            bar.write(f"interrupted during warm-up: nothing saved in {self.run_dir}", file=sys.stderr)
            return
        self.journal.roll_back()  # the replay as it was at the end of the last completed epoch
        self._save(self.restore_point, keep_epoch=False)
        bar.write(
            f"interrupted: saved the state after epoch {self.restore_point['epoch']} to "
            f"{self.run_dir / 'checkpoints' / 'latest.pt'}; continue with --resume {self.run_dir}",
            file=sys.stderr,
        )

    def _load_state(self, state: dict[str, Any]) -> None:
        if tuple(state["dims"]) != self.dims:
            raise ValueError(
                f"checkpoint is for (obs_dim, K, P) = {tuple(state['dims'])}, but this config builds "
                f"{self.dims}: the task, primitives or prior differ from the run's"
            )
        self.agent.load_state_dict(state["agent"])
        if state["replay"] is not None:
            self.replay.load_state_dict(state["replay"])
        self.counters = dict(state["counters"])
        self.epoch = int(state["epoch"])
        _set_rng_states(self.rng, state["rng"])
        if self.pipeline is not None:
            self.pipeline.pending = state.get("pending_collection")
        self.agent.set_epoch(max(self.epoch, 0))


class _ReplayJournal:
    """Adds to the replay buffer, remembering what each add overwrote since the last mark."""

    def __init__(self, replay: ReplayBuffer) -> None:
        self.replay = replay
        self.mark()

    def mark(self) -> None:
        """Remember the replay's current state as the one to roll back to."""
        self.pointer, self.size = self.replay.pointer, self.replay.size
        self.rng_state = copy.deepcopy(self.replay.rng.bit_generator.state)
        self.overwritten: list[tuple[int, dict[str, Any]]] = []

    def add(self, obs, k, x, reward, next_obs, terminal) -> None:
        """replay.add of one transition, saving the row it replaces if that row held data."""
        slot = self.replay.pointer
        if slot < self.replay.size:
            fields = ReplayBuffer.FIELDS
            self.overwritten.append(
                (slot, {name: getattr(self.replay, name)[slot].copy() for name in fields})
            )
        self.replay.add(obs, k, x, reward, next_obs, terminal)

    def roll_back(self) -> None:
        """Undo every add since the last mark, including the sampling RNG's advance."""
        for slot, row in reversed(self.overwritten):
            for name, value in row.items():
                getattr(self.replay, name)[slot] = value
        self.replay.pointer, self.replay.size = self.pointer, self.size
        self.replay.rng.bit_generator.state = self.rng_state
        self.overwritten = []


def _rng_states(rng: np.random.Generator) -> dict[str, Any]:
    states = {
        "numpy": copy.deepcopy(rng.bit_generator.state),
        "torch": torch.get_rng_state(),
        "python": random.getstate(),
    }
    if torch.cuda.is_available():
        states["cuda"] = torch.cuda.get_rng_state_all()
    return states


def _set_rng_states(rng: np.random.Generator, states: dict[str, Any]) -> None:
    rng.bit_generator.state = states["numpy"]
    torch.set_rng_state(states["torch"])
    random.setstate(states["python"])
    if "cuda" in states and torch.cuda.is_available():
        torch.cuda.set_rng_state_all(states["cuda"])


def _resumed_config(saved: TrainConfig, requested: TrainConfig | None) -> TrainConfig:
    if requested is None:
        return saved
    saved_dict, requested_dict = _flatten(dataclasses.asdict(saved)), _flatten(dataclasses.asdict(requested))
    changed = sorted(
        k for k in saved_dict if saved_dict[k] != requested_dict.get(k) and k not in RESUMABLE_CHANGES
    )
    if changed:
        raise UserError(
            f"a resumed run keeps its config; these fields differ from the run's: {', '.join(changed)} "
            f"(only {', '.join(RESUMABLE_CHANGES)} may change)"
        )
    return requested


def _flatten(data: dict[str, Any], prefix: str = "") -> dict[str, Any]:
    flat: dict[str, Any] = {}
    for key, value in data.items():
        if isinstance(value, dict):
            flat.update(_flatten(value, f"{prefix}{key}."))
        else:
            flat[prefix + key] = value
    return flat


def _new_run_dir(out: Path, cfg: TrainConfig) -> Path:
    stamp = datetime.now().strftime("%Y%m%d-%H%M%S")
    base = f"{cfg.env.task}_{cfg.preset}_s{cfg.seed}_{stamp}"
    run_dir, n = out / base, 1
    while run_dir.exists():  # two runs started in the same second
        n += 1
        run_dir = out / f"{base}-{n}"
    run_dir.mkdir(parents=True)
    return run_dir


def _write_config(run_dir: Path, cfg: TrainConfig) -> None:
    data = {
        **dataclasses.asdict(cfg),
        "maple_rl_version": __version__,
        "platform": {**cpu_info(), "torch_threads": resolve_threads(cfg.torch_threads)},
    }
    (run_dir / "config.json").write_text(json.dumps(data, indent=2))


def _bar_fields(row: dict[str, Any], updates: int) -> dict[str, str]:
    fields = {"steps": str(row["env_steps"])}
    if row.get("eval/success_rate") is not None:
        fields["eval_succ"] = f"{row['eval/success_rate']:.2f}"
    if row.get("expl/return") is not None:
        fields["return"] = f"{row['expl/return']:.1f}"
    if row.get("expl/episodes") and row["time/explore_s"] > 0:
        usage = sum(value for key, value in row.items() if key.startswith("expl/usage/"))
        fields["prim/s"] = f"{usage / row['time/explore_s']:.1f}"
    if row["time/train_s"] > 0 and row.get("train/q1_loss") is not None:
        fields["upd/s"] = f"{updates / row['time/train_s']:.1f}"
    return fields
