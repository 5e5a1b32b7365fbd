"""The hybrid-SAC update written plainly in fp32, as the original code does it (tests and benchmark only).

A module per parameter head called in a Python loop, Q evaluated per primitive, every head run for the
target, one optimizer per network stepped in MAPLE's order (alphas, policy, Q1, Q2). It shares the
loss definition with `maple_rl.learner.sac.HybridSAC`, which must give the same numbers faster.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from maple_rl.learner.config import entropy_targets
from maple_rl.learner.networks import StackedMLP, split_gaussian, tanh_gaussian_log_prob
from maple_rl.learner.replay import Batch
from maple_rl.learner.sac import HybridSAC, UpdateNoise, log_probs_from_logits, q_input

NETWORKS = ("task_policy", "param_policy", "q", "q_target")


def mlp_like(stacked: StackedMLP, member: int) -> nn.Sequential:
    """An nn.Linear/ReLU copy of one member of a stacked MLP."""
    layers: list[nn.Module] = []
    for weight, bias in zip(stacked.weights, stacked.biases, strict=True):
        linear = nn.Linear(weight.shape[1], weight.shape[2])
        with torch.no_grad():
            linear.weight.copy_(weight[member].T)
            linear.bias.copy_(bias[member, 0])
        layers += [linear, nn.ReLU()]
    return nn.Sequential(*layers[:-1]).to(stacked.weights[0].device)


class ReferenceHybridSAC:
    """Straightforward fp32 hybrid SAC, built as a copy of a HybridSAC (same weights, same schedule)."""

    def __init__(self, agent: HybridSAC) -> None:
        self.config, self.device = agent.config, agent.device
        self.num_primitives, self.param_dim = agent.num_primitives, agent.param_dim
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(int(torch.randint(0, 2**62, ()).item()))
        self.members: dict[str, list[nn.Sequential]] = {
            name: [mlp_like(getattr(agent, name), i) for i in range(len(getattr(agent, name).weights[0]))]
            for name in NETWORKS
        }
        self.task_policy = self.members["task_policy"][0]
        self.heads = self.members["param_policy"]
        self.q1, self.q2 = self.members["q"]
        self.q1_target, self.q2_target = self.members["q_target"]
        self.log_alpha_s = agent.log_alpha_s.detach().clone().requires_grad_(True)
        self.log_alpha_p = agent.log_alpha_p.detach().clone().requires_grad_(True)
        policy_parameters = [
            *self.task_policy.parameters(),
            *(p for head in self.heads for p in head.parameters()),
        ]
        lr = self.config.lr
        self.optimizers = {
            "alpha_s_loss": torch.optim.Adam([self.log_alpha_s], lr=lr),
            "alpha_p_loss": torch.optim.Adam([self.log_alpha_p], lr=lr),
            "policy_loss": torch.optim.Adam(policy_parameters, lr=lr),
            "q1_loss": torch.optim.Adam(self.q1.parameters(), lr=lr),
            "q2_loss": torch.optim.Adam(self.q2.parameters(), lr=lr),
        }
        self.set_epoch(agent.epoch)

    def set_epoch(self, epoch: int) -> None:
        """Same entropy-target schedule as HybridSAC."""
        self.target_entropy_s, self.target_entropy_p = entropy_targets(
            self.config, self.num_primitives, self.param_dim, epoch
        )

    def _log_probs(self, obs: Tensor) -> Tensor:
        return log_probs_from_logits(self.task_policy(obs))

    def _one_hot(self, k: int | Tensor, batch_size: int) -> Tensor:
        index = torch.full((batch_size,), k, device=self.device) if isinstance(k, int) else k
        return nn.functional.one_hot(index, self.num_primitives).float()

    def compute_losses(self, batch: Batch, noise: UpdateNoise | None = None) -> dict[str, Tensor]:
        """The five losses of one update (scalar tensors)."""
        K, B = self.num_primitives, len(batch.obs)
        if noise is None:
            noise = UpdateNoise.sample(B, K, self.param_dim, self.device, self.generator)
        alpha_s, alpha_p = self.log_alpha_s.exp().detach(), self.log_alpha_p.exp().detach()

        with torch.no_grad():
            next_log_probs = self._log_probs(batch.next_obs)
            next_k = (next_log_probs + noise.next_gumbel).argmax(dim=-1)
            every_head = torch.stack([head(batch.next_obs) for head in self.heads])  # (K, B, 2P)
            next_mean, next_log_std = split_gaussian(every_head[next_k, torch.arange(B)])
            next_pre_tanh = next_mean + next_log_std.exp() * noise.next_eps
            next_log_pi_p = tanh_gaussian_log_prob(noise.next_eps, next_log_std, next_pre_tanh)
            next_log_pi_s = next_log_probs.gather(-1, next_k[:, None]).squeeze(-1)
            next_input = q_input(batch.next_obs, self._one_hot(next_k, B), torch.tanh(next_pre_tanh))
            next_q = torch.min(self.q1_target(next_input), self.q2_target(next_input)).squeeze(-1)
            soft_value = next_q - alpha_p * next_log_pi_p - alpha_s * next_log_pi_s
            q_target = batch.reward + self.config.gamma * (1.0 - batch.terminal) * soft_value

        replayed = q_input(batch.obs, self._one_hot(batch.k, B), batch.x)
        q1_loss = (self.q1(replayed).squeeze(-1) - q_target).square().mean()
        q2_loss = (self.q2(replayed).squeeze(-1) - q_target).square().mean()

        log_probs = self._log_probs(batch.obs)
        policy_terms, log_pi_s_terms, log_pi_p_terms = [], [], []
        for k, head in enumerate(self.heads):
            mean, log_std = split_gaussian(head(batch.obs))
            pre_tanh = mean + log_std.exp() * noise.policy_eps[k]
            log_pi_p = tanh_gaussian_log_prob(noise.policy_eps[k], log_std, pre_tanh)
            new_input = q_input(batch.obs, self._one_hot(k, B), torch.tanh(pre_tanh))
            q_new = torch.min(self.q1(new_input), self.q2(new_input)).squeeze(-1)
            weight = log_probs[:, k].exp()
            policy_terms.append(weight * (alpha_p * log_pi_p + alpha_s * log_probs[:, k] - q_new))
            log_pi_s_terms.append(weight * log_probs[:, k])
            log_pi_p_terms.append(weight * log_pi_p)
        policy_loss = sum(policy_terms).mean()
        expected_log_pi_s = sum(log_pi_s_terms).mean()
        expected_log_pi_p = sum(log_pi_p_terms).mean()
        return {
            "q1_loss": q1_loss,
            "q2_loss": q2_loss,
            "policy_loss": policy_loss,
            "alpha_s_loss": -self.log_alpha_s * (expected_log_pi_s + self.target_entropy_s).detach(),
            "alpha_p_loss": -self.log_alpha_p * (expected_log_pi_p + self.target_entropy_p).detach(),
        }

    def update(self, batch: Batch, noise: UpdateNoise | None = None) -> dict[str, float]:
        """One step per optimizer in MAPLE's order, then the Polyak target update."""
        losses = self.compute_losses(batch, noise)
        for name, optimizer in self.optimizers.items():
            optimizer.zero_grad()  # also clears Q gradients left by the policy loss
            losses[name].backward()
            optimizer.step()
        with torch.no_grad():
            for target, source in ((self.q1_target, self.q1), (self.q2_target, self.q2)):
                for target_param, param in zip(target.parameters(), source.parameters(), strict=True):
                    target_param.mul_(1.0 - self.config.tau).add_(param, alpha=self.config.tau)
        return {name: loss.item() for name, loss in losses.items()}

    def stacked(self, name: str, grad: bool = False) -> list[Tensor]:
        """Weights (or gradients) of network `name` in StackedMLP layout, to compare with HybridSAC."""
        linears = [[m for m in member if isinstance(m, nn.Linear)] for member in self.members[name]]
        weights, biases = [], []
        for layer in range(len(linears[0])):
            pairs = [(lin[layer].weight, lin[layer].bias) for lin in linears]
            pairs = [(w.grad, b.grad) if grad else (w, b) for w, b in pairs]
            weights.append(torch.stack([w.T for w, _ in pairs]))
            biases.append(torch.stack([b[None] for _, b in pairs]))
        return weights + biases  # the order of StackedMLP.parameters()
