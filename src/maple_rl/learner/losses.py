"""MAPLE's hybrid-SAC losses in plain torch on plain networks: the definition of the learner's update.

A decision is a primitive k ~ pi(k|s) (the task policy's K logits) and its parameters x = tanh(u),
u ~ N(mu_k(s), sigma_k(s)) (head k of the parameter policy pi_param). The twin critics Q_1, Q_2 read
(s, one-hot(k), x), Q'_1, Q'_2 are their Polyak targets, alpha_task and alpha_param the task and parameter
temperatures, whose entropy targets `config.entropy_targets` sets per epoch; E is the batch mean.
The affordance penalty and the prior's shaping bonus are in the reward r (environment, collector).
docs/algorithm.md writes these out; `reference.ReferenceHybridSAC` steps them; `sac.HybridSAC`
computes the same numbers faster (tests/test_learner.py).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
from torch import Tensor, nn

from maple_rl.learner.networks import LOGIT_LIMIT, split_gaussian, tanh_gaussian_log_prob
from maple_rl.learner.replay import Batch


@dataclass
class Networks:
    """Task policy s -> K logits, K heads s -> [mean, log-std] (2P each), twin critics, their targets."""

    task_policy: nn.Module
    heads: list[nn.Module]
    q1: nn.Module
    q2: nn.Module
    q1_target: nn.Module
    q2_target: nn.Module


def log_probs_from_logits(logits: Tensor) -> Tensor:
    """log pi(k | s) from task-policy logits (clamped to +-LOGIT_LIMIT), over the last dim."""
    return torch.log_softmax(logits.clamp(-LOGIT_LIMIT, LOGIT_LIMIT), dim=-1)


def q_input(obs: Tensor, one_hot: Tensor, x: Tensor) -> Tensor:
    """The critics' input concat(s, one-hot(k), x); no masking of parameter dims a primitive ignores."""
    return torch.cat([obs, one_hot, x], dim=-1)


def tanh_gaussian(head_output: Tensor, noise: Tensor) -> tuple[Tensor, Tensor]:
    """(x, log pi_param(x | s, k)): x = tanh(mu + sigma noise) from a head's output, reparameterised."""
    mean, log_std = split_gaussian(head_output)
    pre_tanh = mean + log_std.exp() * noise
    log_prob = tanh_gaussian_log_prob(noise, log_std, pre_tanh)
    return torch.tanh(pre_tanh), log_prob


def critic_losses(
    nets: Networks,
    batch: Batch,
    next_gumbel: Tensor,
    next_eps: Tensor,
    alpha_task: Tensor,
    alpha_param: Tensor,
    gamma: float,
) -> tuple[Tensor, Tensor]:
    """The two critics' losses (L_Q1, L_Q2) on replayed transitions (s, k, x, r, s', d).

    L_Qi = E (Q_i(s, k, x) - y)^2, y = r + gamma (1 - d) (min_j Q'_j(s', k', x')
    - alpha_param log pi_param(x'|s', k') - alpha_task log pi(k'|s')) for ONE sampled k' ~ pi(.|s')
    (Gumbel-max: argmax of log pi + next_gumbel) and x' ~ pi_param(.|s', k').
    """
    num_primitives, rows = len(nets.heads), torch.arange(len(batch.obs), device=batch.obs.device)
    with torch.no_grad():
        next_log_pi = log_probs_from_logits(nets.task_policy(batch.next_obs))
        next_k = (next_log_pi + next_gumbel).argmax(dim=-1)
        every_head = torch.stack([head(batch.next_obs) for head in nets.heads])  # (K, B, 2P)
        next_x, next_log_pi_param = tanh_gaussian(every_head[next_k, rows], next_eps)
        next_input = q_input(batch.next_obs, nn.functional.one_hot(next_k, num_primitives).float(), next_x)
        next_q = torch.min(nets.q1_target(next_input), nets.q2_target(next_input)).squeeze(-1)
        soft_value = next_q - alpha_param * next_log_pi_param - alpha_task * next_log_pi[rows, next_k]
        y = batch.reward + gamma * (1.0 - batch.terminal) * soft_value
    replayed = q_input(batch.obs, nn.functional.one_hot(batch.k, num_primitives).float(), batch.x)
    q1_loss, q2_loss = ((q(replayed).squeeze(-1) - y).square().mean() for q in (nets.q1, nets.q2))
    return q1_loss, q2_loss


def policy_loss(
    nets: Networks, obs: Tensor, policy_eps: Tensor, alpha_task: Tensor, alpha_param: Tensor
) -> tuple[Tensor, Tensor, Tensor]:
    """The policy loss and the two expectations the temperatures need, over all K primitives.

    L_pi = E sum_k pi(k|s) (alpha_param log pi_param(x_k|s, k) + alpha_task log pi(k|s)
    - min_j Q_j(s, k, x_k)), x_k from head k with noise policy_eps[k]; returned with
    E sum_k pi(k|s) log pi(k|s) and E sum_k pi(k|s) log pi_param(x_k|s, k). Only the policies step on it
    (the critics' gradients are dropped).
    """
    log_pi = log_probs_from_logits(nets.task_policy(obs))
    loss_terms, log_pi_task_terms, log_pi_param_terms = [], [], []
    for k, head in enumerate(nets.heads):
        x, log_pi_param = tanh_gaussian(head(obs), policy_eps[k])
        one_hot = nn.functional.one_hot(torch.full((len(obs),), k, device=obs.device), len(nets.heads))
        new_input = q_input(obs, one_hot.float(), x)
        min_q = torch.min(nets.q1(new_input), nets.q2(new_input)).squeeze(-1)
        weight = log_pi[:, k].exp()
        loss_terms.append(weight * (alpha_param * log_pi_param + alpha_task * log_pi[:, k] - min_q))
        log_pi_task_terms.append(weight * log_pi[:, k])
        log_pi_param_terms.append(weight * log_pi_param)
    return sum(loss_terms).mean(), sum(log_pi_task_terms).mean(), sum(log_pi_param_terms).mean()


def temperature_loss(log_alpha: Tensor, expected_log_pi: Tensor, target_entropy: float) -> Tensor:
    """A temperature's loss, for the task (alpha_task) and the parameter (alpha_param) temperature alike.

    L_alpha = -log alpha (E log pi + target), E log pi without gradient: alpha rises while the entropy
    -E log pi is below its target. Task: log alpha_task with E sum_k pi log pi(k|s); parameters:
    log alpha_param with E sum_k pi(k|s) log pi_param(x_k|s, k) (the expectations `policy_loss` returns).
    """
    return -log_alpha * (expected_log_pi + target_entropy).detach()
