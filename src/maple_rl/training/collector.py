"""Runs episodes with the agent: exploration into the replay buffer, deterministic evaluation, stats.

Budgets count low-level steps (`info["low_level_steps"]`, the original code's counting) or primitives
(the thesis's). As MAPLE's path collector (`discard_incomplete_paths=True`), a collection starts a new
episode only while the budget left holds a whole one (the horizon, where the budget counts in the
horizon's unit or in primitives), so every episode runs to its horizon. A primitive the horizon cut
short (`info["cut"]`) is not part of the episode, as in the original code: its transition is dropped
from the replay and its steps, reward and success are left out of the episode's statistics.

Episode `return` is the sum of the environment's rewards (task reward times reward scale, minus the
affordance penalty); the prior-knowledge shaping bonus is kept apart (`shaping_mean`) so returns
compare across runs with and without a prior.
"""

from __future__ import annotations

from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, Protocol

import gymnasium as gym
import numpy as np
from tqdm import tqdm

from maple_rl.prior import PriorKnowledge, parse_sequence, sequence_from_gesture_file
from maple_rl.training.config import PriorConfig


class Agent(Protocol):
    """What the collector needs of the learner (`HybridSAC.act`)."""

    def act(self, obs: np.ndarray, deterministic: bool = False) -> tuple[int, np.ndarray, np.ndarray]:
        """(primitive index, params (P,), task-policy softmax (K,))."""
        ...


class Replay(Protocol):
    """What the collector needs of the replay buffer."""

    def add(self, obs, k, x, reward, next_obs, terminal) -> None:
        """Store one transition."""
        ...


@dataclass
class EpisodeStats:
    """One episode's outcome: what reports and progress.csv summarise."""

    ret: float = 0.0
    success: bool = False  # task success at any step
    solved_at: int | None = None  # primitives executed when the task first succeeded (the task sketch's end)
    stage_success: dict[str, bool] = field(default_factory=dict)  # per stage, at any step
    primitives: list[str] = field(default_factory=list)
    low_level_steps: int = 0
    affordances: list[float] = field(default_factory=list)
    shaping: list[float] = field(default_factory=list)
    steps: list[dict[str, Any]] | None = None  # per primitive, when the collector traces

    def to_json(self) -> dict[str, Any]:
        """The episode as written to eval/epoch_NNNNN.json (with `steps` when traced)."""
        episode = {
            "primitives": self.primitives,
            "success": self.success,
            "solved_at": self.solved_at,
            "return": self.ret,
            "stage_success": self.stage_success,
        }
        if self.steps is not None:
            episode["steps"] = self.steps
        return episode


def build_prior(cfg: PriorConfig, primitive_names: list[str]) -> PriorKnowledge | None:
    """The PriorKnowledge a PriorConfig describes, or None when no prior source is given."""
    if cfg.gestures is not None:
        sequence = sequence_from_gesture_file(cfg.gestures, primitive_names)
    elif cfg.sequence is not None or cfg.file is not None:
        sequence = parse_sequence(
            cfg.sequence if cfg.sequence is not None else Path(cfg.file), primitive_names
        )
    else:
        return None
    return PriorKnowledge(sequence.matrix, alpha_o=cfg.alpha_o)


def agent_obs_dim(env: gym.Env, prior: PriorKnowledge | None, prior_cfg: PriorConfig) -> int:
    """Observation size the agent sees: the env's, plus K when o_p(t) is appended."""
    extra = prior.num_primitives if prior is not None and prior_cfg.as_input else 0
    return int(env.observation_space.shape[0]) + extra


class Collector:
    """Runs episodes of `env` with `agent`; episode seeds come from the trainer's numpy Generator.

    With `trace`, each episode also keeps a record of every primitive (`EpisodeStats.steps`): its
    name, target, low-level steps, reward, affordance score, stage rewards and stage flags.
    """

    def __init__(
        self,
        env: gym.Env,
        agent: Agent,
        rng: np.random.Generator,
        prior: PriorKnowledge | None = None,
        prior_cfg: PriorConfig | None = None,
        trace: bool = False,
    ) -> None:
        self.env, self.agent, self.rng, self.trace = env, agent, rng, trace
        self.prior = prior
        prior_cfg = prior_cfg or PriorConfig()
        self.prior_as_input = prior is not None and prior_cfg.as_input
        self.prior_shaping = prior is not None and prior_cfg.shaping
        self.shaping_on_action = prior_cfg.shaping_on == "action"

    def collect(
        self,
        budget: int,
        unit: str,
        deterministic: bool,
        replay: Replay | None = None,
        on_step: Callable[[int], object] | None = None,
    ) -> list[EpisodeStats]:
        """New episodes until `budget` low-level steps ("steps") or primitives ("primitives") are used.

        `on_step(n)` is called after every primitive with the budget it used (for progress bars).
        """
        episodes: list[EpisodeStats] = []
        used = 0
        whole_episode = self.episode_limit(unit)
        while used < budget and budget - used >= whole_episode:
            stats = self.run_episode(deterministic, replay, budget - used, unit, on_step)
            used += stats.low_level_steps if unit == "steps" else len(stats.primitives)
            episodes.append(stats)
        return episodes

    def episode_limit(self, unit: str) -> int:
        """The most budget (in `unit`) an episode can use: the horizon, or 1 where it is unknown.

        A primitive takes at least one low-level step, so a horizon in steps also bounds the
        primitives; a horizon in primitives does not bound the steps.
        """
        if unit == self.env.horizon_unit or unit == "primitives":
            return int(self.env.horizon)
        return 1

    def collect_episodes(self, count: int, deterministic: bool) -> list[EpisodeStats]:
        """Exactly `count` whole episodes, nothing stored (evaluation of a saved run); a bar on a terminal."""
        episodes = tqdm(range(count), unit="episode", disable=None, leave=False, dynamic_ncols=True)
        return [self.run_episode(deterministic) for _ in episodes]

    def run_episode(
        self,
        deterministic: bool,
        replay: Replay | None = None,
        budget: float = float("inf"),
        unit: str = "steps",
        on_step: Callable[[int], object] | None = None,
    ) -> EpisodeStats:
        """One episode from a fresh reset, ended by the env or by `budget` (in `unit`) running out."""
        obs, _ = self.env.reset(seed=int(self.rng.integers(2**31)))
        stats = EpisodeStats(steps=[] if self.trace else None)
        t = 0
        agent_obs = self.agent_obs(obs, t)
        while True:
            k, x, probs = self.agent.act(agent_obs, deterministic=deterministic)
            next_obs, reward, terminated, truncated, info = self.env.step((k, x))
            shaping = self._shaping(k, probs, t) if self.prior_shaping else 0.0
            t += 1
            next_agent_obs = self.agent_obs(next_obs, t)
            if not info["cut"]:
                if replay is not None:
                    replay.add(agent_obs, k, x, float(reward) + shaping, next_agent_obs, float(terminated))
                self._record(stats, info, float(reward), shaping)
            used = stats.low_level_steps if unit == "steps" else len(stats.primitives)
            if on_step is not None:
                on_step(int(info["low_level_steps"]) if unit == "steps" else 1)
            if terminated or truncated or used >= budget:
                return stats
            agent_obs = next_agent_obs

    def _shaping(self, k: int, probs: np.ndarray, t: int) -> float:
        return self.prior.shaping(self.prior.one_hot(k) if self.shaping_on_action else probs, t)

    def agent_obs(self, obs: np.ndarray, t: int) -> np.ndarray:
        """What the agent sees at primitive step t: the env's observation, plus the prior's o_p(t) when
        the prior is a policy input."""
        obs = np.asarray(obs, dtype=np.float32)
        return np.concatenate([obs, self.prior.vector(t)]) if self.prior_as_input else obs

    def _record(self, stats: EpisodeStats, info: dict, reward: float, shaping: float) -> None:
        stats.ret += reward
        stats.primitives.append(info["primitive"])
        if info["success"] and not stats.success:
            stats.success, stats.solved_at = True, len(stats.primitives)
        for name, done in info["stage_success"].items():
            stats.stage_success[name] = stats.stage_success.get(name, False) or bool(done)
        stats.low_level_steps += int(info["low_level_steps"])
        stats.affordances.append(float(info["affordance"]))
        if self.prior_shaping:
            stats.shaping.append(shaping)
        if stats.steps is not None:
            target = info["target"]
            stats.steps.append(
                {
                    "primitive": info["primitive"],
                    "target": None if target is None else [float(v) for v in target],
                    "low_level_steps": int(info["low_level_steps"]),
                    "reward": reward,
                    "affordance": float(info["affordance"]),
                    "stage_rewards": {name: float(v) for name, v in info["stage_rewards"].items()},
                    "stage_success": {name: bool(v) for name, v in info["stage_success"].items()},
                }
            )


def summarize(episodes: list[EpisodeStats], primitive_names: list[str], prefix: str) -> dict[str, float]:
    """progress.csv values of episodes: success rate, return, count, stages, usage counts, affordance (all
    primitives and per primitive)."""
    if not episodes:
        return {}
    row: dict[str, float] = {
        f"{prefix}/success_rate": float(np.mean([e.success for e in episodes])),
        f"{prefix}/return": float(np.mean([e.ret for e in episodes])),
        f"{prefix}/episodes": len(episodes),
    }
    for name in episodes[0].stage_success:
        row[f"{prefix}/stage/{name}"] = float(np.mean([e.stage_success.get(name, False) for e in episodes]))
    calls = [(name, score) for e in episodes for name, score in zip(e.primitives, e.affordances, strict=True)]
    for name in primitive_names:
        scores = [score for called, score in calls if called == name]
        row[f"{prefix}/usage/{name}"] = len(scores)
        if scores:  # a primitive not called this epoch leaves its affordance cell empty
            row[f"{prefix}/affordance/{name}"] = float(np.mean(scores))
    row[f"{prefix}/affordance_mean"] = float(np.mean([score for _, score in calls]))
    return row


def shaping_mean(episodes: list[EpisodeStats]) -> float | None:
    """Mean prior-knowledge shaping bonus per transition, None when there was no shaping."""
    shaping = [s for e in episodes for s in e.shaping]
    return float(np.mean(shaping)) if shaping else None
