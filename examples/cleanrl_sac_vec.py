"""A CleanRL-style single-file SAC over `gymnasium.make_vec` on MAPLE's flat action layout.

    python examples/cleanrl_sac_vec.py --task maple_rl/Lift-v0 --num-envs 2 --total-steps 20000

Each sub-env runs in its own process (`--mode async`); one vector step executes one primitive in
each. Sub-envs reset themselves on the step after an episode ends (gymnasium's next-step autoreset):
that step's transition is not stored.
"""

from __future__ import annotations

import argparse
import copy

import gymnasium as gym
import numpy as np
import torch
from torch import nn

import maple_rl  # noqa: F401  (registers the maple_rl/<Task>-v0 ids)


def mlp(inputs: int, outputs: int, hidden: int) -> nn.Sequential:
    """Two hidden ReLU layers."""
    return nn.Sequential(
        nn.Linear(inputs, hidden), nn.ReLU(), nn.Linear(hidden, hidden), nn.ReLU(), nn.Linear(hidden, outputs)
    )


class Actor(nn.Module):
    """A tanh-squashed Gaussian policy over the flat action Box(-1, 1)."""

    def __init__(self, obs_dim: int, act_dim: int, hidden: int) -> None:
        super().__init__()
        self.net = mlp(obs_dim, 2 * act_dim, hidden)

    def forward(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """A sampled action and its log-probability."""
        mean, log_std = self.net(obs).chunk(2, dim=-1)
        normal = torch.distributions.Normal(mean, log_std.clamp(-5.0, 2.0).exp())
        raw = normal.rsample()
        action = torch.tanh(raw)
        log_prob = (normal.log_prob(raw) - torch.log1p(-action.pow(2) + 1e-6)).sum(-1)
        return action, log_prob


def main(argv: list[str] | None = None) -> dict:
    """Collect with --num-envs sub-envs, update after every vector step once --learning-starts is reached."""
    parser = argparse.ArgumentParser(
        description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter
    )
    parser.add_argument("--task", default="maple_rl/Lift-v0", help="a maple_rl gymnasium id")
    parser.add_argument("--num-envs", type=int, default=2)
    parser.add_argument("--mode", default="async", choices=["async", "sync"])
    parser.add_argument("--total-steps", type=int, default=20_000, help="primitives over all sub-envs")
    parser.add_argument("--learning-starts", type=int, default=1_000)
    parser.add_argument("--batch-size", type=int, default=256)
    parser.add_argument("--hidden", type=int, default=256)
    parser.add_argument("--gamma", type=float, default=0.99)
    parser.add_argument("--tau", type=float, default=0.005)
    parser.add_argument("--lr", type=float, default=3e-4)
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    torch.manual_seed(args.seed)

    envs = gym.make_vec(args.task, num_envs=args.num_envs, vectorization_mode=args.mode, flat_action=True)
    obs_dim, act_dim = envs.single_observation_space.shape[0], envs.single_action_space.shape[0]
    actor = Actor(obs_dim, act_dim, args.hidden)
    critics = nn.ModuleList([mlp(obs_dim + act_dim, 1, args.hidden) for _ in range(2)])
    targets = copy.deepcopy(critics)
    log_alpha = torch.zeros(1, requires_grad=True)
    actor_opt = torch.optim.Adam(actor.parameters(), lr=args.lr)
    critic_opt = torch.optim.Adam(critics.parameters(), lr=args.lr)
    alpha_opt = torch.optim.Adam([log_alpha], lr=args.lr)
    target_entropy = -float(act_dim)

    size = args.total_steps
    buffer = {
        "obs": np.zeros((size, obs_dim), np.float32),
        "act": np.zeros((size, act_dim), np.float32),
        "rew": np.zeros(size, np.float32),
        "next": np.zeros((size, obs_dim), np.float32),
        "term": np.zeros(size, np.float32),
    }
    stored, episodes, successes = 0, 0, 0
    envs.action_space.seed(args.seed)
    obs, _ = envs.reset(seed=args.seed)
    resetting = np.zeros(args.num_envs, bool)
    for _ in range(args.total_steps // args.num_envs):
        if stored < args.learning_starts:
            actions = envs.action_space.sample()
        else:
            with torch.no_grad():
                actions = actor(torch.as_tensor(obs))[0].numpy()
        next_obs, rewards, terminated, truncated, infos = envs.step(actions)
        for i in np.flatnonzero(~resetting):
            for key, value in zip(
                buffer, (obs[i], actions[i], rewards[i], next_obs[i], terminated[i]), strict=True
            ):
                buffer[key][stored] = value
            stored += 1
        ended = (terminated | truncated) & ~resetting
        episodes += int(ended.sum())
        successes += int((ended & infos["success"]).sum())
        resetting, obs = terminated | truncated, next_obs

        if stored >= max(args.learning_starts, args.batch_size):
            batch = {
                k: torch.as_tensor(v[np.random.randint(stored, size=args.batch_size)])
                for k, v in buffer.items()
            }
            alpha = log_alpha.exp().detach()
            with torch.no_grad():
                next_act, next_log_prob = actor(batch["next"])
                next_in = torch.cat([batch["next"], next_act], -1)
                next_q = torch.min(*(t(next_in).squeeze(-1) for t in targets)) - alpha * next_log_prob
                target = batch["rew"] + args.gamma * (1.0 - batch["term"]) * next_q
            q_in = torch.cat([batch["obs"], batch["act"]], -1)
            critic_loss = sum(((c(q_in).squeeze(-1) - target) ** 2).mean() for c in critics)
            critic_opt.zero_grad()
            critic_loss.backward()
            critic_opt.step()

            action, log_prob = actor(batch["obs"])
            q = torch.min(*(c(torch.cat([batch["obs"], action], -1)).squeeze(-1) for c in critics))
            actor_loss = (alpha * log_prob - q).mean()
            actor_opt.zero_grad()
            actor_loss.backward()
            actor_opt.step()
            alpha_loss = -(log_alpha * (log_prob.detach() + target_entropy)).mean()
            alpha_opt.zero_grad()
            alpha_loss.backward()
            alpha_opt.step()
            with torch.no_grad():
                for target_p, p in zip(targets.parameters(), critics.parameters(), strict=True):
                    target_p.lerp_(p, args.tau)
    envs.close()
    result = {"transitions": stored, "episodes": episodes, "successes": successes}
    print(result)
    return result


if __name__ == "__main__":
    main()
