"""The hybrid-SAC update written plainly in fp32: the readable learner, built from `learner.losses`.

One nn.Sequential per network and per parameter head, the heads called in a Python loop, Q evaluated
per primitive, every head run for the target, and one Adam optimizer per network stepped in MAPLE's
order (alphas, policy, Q1, Q2), then the Polyak update. `maple_rl.learner.sac.HybridSAC` computes the
same losses faster; tests/test_learner.py holds it to this learner, and `maple-rl bench learner` times
the two against each other.
"""

from __future__ import annotations

import torch
from torch import Tensor, nn

from maple_rl.learner.config import entropy_targets
from maple_rl.learner.losses import Networks, critic_losses, policy_loss, temperature_loss
from maple_rl.learner.networks import StackedMLP
from maple_rl.learner.noise import UpdateNoise
from maple_rl.learner.replay import Batch
from maple_rl.learner.sac import HybridSAC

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
    """Plain fp32 hybrid SAC on `learner.losses`, a copy of a HybridSAC (same weights, same schedule)."""

    def __init__(self, agent: HybridSAC) -> None:
        self.config, self.device = agent.config, agent.device
        self.num_primitives, self.param_dim = agent.num_primitives, agent.param_dim
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(int(torch.randint(0, 2**62, ()).item()))
        self.members: dict[str, list[nn.Sequential]] = {
            name: [mlp_like(getattr(agent, name), i) for i in range(len(getattr(agent, name).weights[0]))]
            for name in NETWORKS
        }
        self.nets = Networks(
            self.members["task_policy"][0],
            self.members["param_policy"],
            *self.members["q"],
            *self.members["q_target"],
        )
        self.log_alpha_task = agent.log_alpha_task.detach().clone().requires_grad_(True)
        self.log_alpha_param = agent.log_alpha_param.detach().clone().requires_grad_(True)
        policy_parameters = [
            *self.nets.task_policy.parameters(),
            *(p for head in self.nets.heads for p in head.parameters()),
        ]
        lr = self.config.lr
        self.optimizers = {
            "alpha_task_loss": torch.optim.Adam([self.log_alpha_task], lr=lr),
            "alpha_param_loss": torch.optim.Adam([self.log_alpha_param], lr=lr),
            "policy_loss": torch.optim.Adam(policy_parameters, lr=lr),
            "q1_loss": torch.optim.Adam(self.nets.q1.parameters(), lr=lr),
            "q2_loss": torch.optim.Adam(self.nets.q2.parameters(), lr=lr),
        }
        self.set_epoch(agent.epoch)

    def set_epoch(self, epoch: int) -> None:
        """Same entropy-target schedule as HybridSAC."""
        self.target_entropy_task, self.target_entropy_param = entropy_targets(
            self.config, self.num_primitives, self.param_dim, epoch
        )

    def compute_losses(self, batch: Batch, noise: UpdateNoise | None = None) -> dict[str, Tensor]:
        """The five losses of one update (scalar tensors), as `learner.losses` defines them."""
        if noise is None:
            noise = UpdateNoise.sample(
                len(batch.obs), self.num_primitives, self.param_dim, self.device, self.generator
            )
        alpha_task, alpha_param = self.log_alpha_task.exp().detach(), self.log_alpha_param.exp().detach()
        q1_loss, q2_loss = critic_losses(
            self.nets, batch, noise.next_gumbel, noise.next_eps, alpha_task, alpha_param, self.config.gamma
        )
        loss, expected_log_pi_task, expected_log_pi_param = policy_loss(
            self.nets, batch.obs, noise.policy_eps, alpha_task, alpha_param
        )
        return {
            "q1_loss": q1_loss,
            "q2_loss": q2_loss,
            "policy_loss": loss,
            "alpha_task_loss": temperature_loss(
                self.log_alpha_task, expected_log_pi_task, self.target_entropy_task
            ),
            "alpha_param_loss": temperature_loss(
                self.log_alpha_param, expected_log_pi_param, self.target_entropy_param
            ),
        }

    def update(self, batch: Batch, noise: UpdateNoise | None = None) -> dict[str, float]:
        """One step per optimizer in MAPLE's order, then the Polyak target update."""
        losses = self.compute_losses(batch, noise)
        for name, optimizer in self.optimizers.items():
            optimizer.zero_grad()  # also clears Q gradients left by the policy loss
            losses[name].backward()
            optimizer.step()
        with torch.no_grad():
            nets = self.nets
            for target, source in ((nets.q1_target, nets.q1), (nets.q2_target, nets.q2)):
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
