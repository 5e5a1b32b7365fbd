"""Evaluate a saved run: reload its agent from a checkpoint and run deterministic episodes."""

from __future__ import annotations

import json
import shutil
from pathlib import Path
from typing import Any

import numpy as np

from maple_rl.errors import UserError
from maple_rl.learner import HybridSAC
from maple_rl.training.checkpoint import (
    POLICY_NETWORKS,
    find_checkpoint,
    load_checkpoint,
    policy_state,
    save_checkpoint,
)
from maple_rl.training.collector import Collector, agent_obs_dim, build_prior
from maple_rl.training.config import TrainConfig, apply_overrides
from maple_rl.training.setup import build_agent, build_env, read_run_config, resolve_device


def load_agent(run_dir: str | Path, checkpoint: str | Path | None = None, device: str = "cpu") -> HybridSAC:
    """The run's HybridSAC with the checkpoint's weights (default checkpoints/latest.pt)."""
    cfg = read_run_config(Path(run_dir))
    return _load(Path(run_dir), cfg, checkpoint, device)[0]


def evaluate_run(
    run_dir: str | Path,
    checkpoint: str | Path | None = None,
    episodes: int = 50,
    env_overrides: dict[str, Any] | None = None,
    seed: int = 0,
    device: str = "cpu",
    trace: bool = False,
) -> dict[str, Any]:
    """Deterministic episodes of a saved agent: success rate, mean return, each episode's primitives
    (and with `trace`, each primitive's target, reward, affordance and stage rewards)."""
    collector, path, epoch = _evaluation_collector(
        run_dir, checkpoint, episodes, env_overrides, seed, device, trace=trace
    )
    results = collector.collect_episodes(episodes, deterministic=True)
    return {
        "run_dir": str(run_dir),
        "checkpoint": str(path),
        "epoch": epoch,
        "env_overrides": dict(env_overrides or {}),
        "num_episodes": len(results),
        "success_rate": float(np.mean([e.success for e in results])),
        "mean_return": float(np.mean([e.ret for e in results])),
        "episodes": [e.to_json() for e in results],
    }


def evaluate_clutter(
    run_dir: str | Path,
    level: str,
    runs: int = 5,
    episodes: int = 50,
    checkpoint: str | Path | None = None,
    seed: int = 0,
) -> dict[str, Any]:
    """`runs` evaluations under clutter `level`, written to RUN/evaluations/clutter_<level>.json."""
    if runs < 1:
        raise UserError(f"runs must be a positive integer, got {runs}")
    results = [
        evaluate_run(run_dir, checkpoint, episodes, {"clutter": level}, seed=seed + i) for i in range(runs)
    ]
    rates = [r["success_rate"] for r in results]
    summary = {
        "clutter": level,
        "runs": [{"success_rate": r["success_rate"], "return": r["mean_return"]} for r in results],
        "mean": float(np.mean(rates)),
        "std": float(np.std(rates)),
    }
    path = Path(run_dir) / "evaluations" / f"clutter_{level}.json"
    path.parent.mkdir(exist_ok=True)
    path.write_text(json.dumps(summary, indent=2))
    return summary


def record_video(
    run_dir: str | Path,
    path: str | Path,
    episodes: int = 3,
    checkpoint: str | Path | None = None,
    env_overrides: dict[str, Any] | None = None,
    seed: int = 0,
    image_size: int = 320,
) -> dict[str, Any]:
    """Deterministic rollouts rendered to an mp4, one captioned frame per control step."""
    from maple_rl.training.video import VideoWriter  # deferred: imports imageio and PIL

    collector, checkpoint_path, epoch = _evaluation_collector(
        run_dir, checkpoint, episodes, env_overrides, seed, "cpu", render=True, image_size=image_size
    )
    env = collector.env
    writer = VideoWriter(path, fps=10)

    def capture() -> None:
        writer.add(env.render(), f"{env.current_primitive}", env.task.success(env.sim_env))

    env.control_step_hooks.append(capture)
    try:
        results = collector.collect_episodes(episodes, deterministic=True)
    finally:
        writer.close()
        env.close()
    return {
        "video": str(path),
        "checkpoint": str(checkpoint_path),
        "epoch": epoch,
        "frames": writer.frames,
        "success_rate": float(np.mean([e.success for e in results])),
        "episodes": [e.to_json() for e in results],
    }


def _evaluation_collector(
    run_dir: str | Path,
    checkpoint: str | Path | None,
    episodes: int,
    env_overrides: dict[str, Any] | None,
    seed: int,
    device: str,
    trace: bool = False,
    **env_extra: Any,
) -> tuple[Collector, Path, int]:
    """A collector running the saved agent in the run's env (with overrides); the checkpoint and epoch."""
    if episodes < 1:
        raise UserError(f"episodes must be a positive integer, got {episodes}")
    run_dir = Path(run_dir)
    cfg = read_run_config(run_dir)
    cfg = apply_overrides(cfg, {f"env.{key}": value for key, value in (env_overrides or {}).items()})
    agent, path, epoch = _load(run_dir, cfg, checkpoint, device)
    env = build_env(cfg, **env_extra)
    prior = build_prior(cfg.prior, list(env.primitive_names))
    if agent_obs_dim(env, prior, cfg.prior) != agent.obs_dim:
        raise UserError(
            f"the env overrides change the observation size; the agent in {path} needs {agent.obs_dim}"
        )
    return Collector(env, agent, np.random.default_rng(seed), prior, cfg.prior, trace), path, epoch


def _load(
    run_dir: Path, cfg: TrainConfig, checkpoint: str | Path | None, device: str
) -> tuple[HybridSAC, Path, int]:
    path = find_checkpoint(run_dir, checkpoint)
    state = load_checkpoint(path)
    agent = build_agent(cfg, *state["dims"], resolve_device(device))
    if state.get("policy_only"):
        for name in POLICY_NETWORKS:
            getattr(agent, name).load_state_dict(state["agent"][name])
        agent.set_epoch(state["agent"]["epoch"])
    else:
        agent.load_state_dict(state["agent"])
    return agent, path, int(state["epoch"])


def export_policy(run_dir: str | Path, out: str | Path, checkpoint: str | Path | None = None) -> Path:
    """Write `out`, a run directory holding only what acting needs (config.json and the policy networks
    of the checkpoint, default latest.pt): `evaluate_run`, `record_video` and `maple-rl eval` accept it."""
    run_dir, out = Path(run_dir), Path(out)
    read_run_config(run_dir)  # a UserError unless run_dir is a run directory
    path = find_checkpoint(run_dir, checkpoint)
    if out.resolve() == run_dir.resolve():
        raise UserError(f"export into a new folder, not the run directory {run_dir} itself")
    out.mkdir(parents=True, exist_ok=True)
    shutil.copyfile(run_dir / "config.json", out / "config.json")
    save_checkpoint(out / "checkpoints" / "latest.pt", policy_state(load_checkpoint(path)))
    return out
