"""Hybrid SAC (MAPLE): a task policy over K primitives, K parameter policies, twin Q, two temperatures.

The update is the original MAPLE loss as `maple_rl.learner.losses` writes it (full expectation over
primitives for the policy and temperature losses, one sampled (k', x') for the Q target), on stacked
networks (`networks.StackedMLP`):
- the K parameter heads and the twin Q functions are one stack each, every member in the same calls;
- the policy objective scores all K heads' samples with the critics frozen, differentiating into x only;
- the target needs the task policy on s' and only the sampled head k'_i on each s'_i: those rows are
  evaluated along with the policy's own, without gradients (`StackedMLP.forward_with_constants`);
- all five losses come from one forward pass and share one backward and one fused Adam step (their
  parameter sets are disjoint, so this equals stepping the optimizers one after another).
How the networks, the target's sample and the policy objective are computed is chosen once, by
`sac.kernels` (`select_kernels`): plain torch ops on any device (`kernels.PlainKernels`), or on a CPU
the machinery of `learner.cpu` (hand-written backward passes, fused oneDNN matmuls, numba passes, bf16
where the CPU has bf16 units; docs/performance.md#learner-the-update). `maple_rl.learner.reference`
steps the losses of `learner.losses` plainly, in fp32; docs/algorithm.md has them as equations.
"""

from __future__ import annotations

import numpy as np
import torch
from torch import Tensor

from maple_rl.learner.config import SACConfig, entropy_targets
from maple_rl.learner.cpu.kernels import CpuKernels
from maple_rl.learner.cpu.threads import one_thread
from maple_rl.learner.kernels import PlainKernels
from maple_rl.learner.losses import log_probs_from_logits, q_input
from maple_rl.learner.networks import split_gaussian
from maple_rl.learner.noise import UpdateNoise
from maple_rl.learner.precision import use_bf16
from maple_rl.learner.replay import Batch

LOSS_KEYS = ("q1_loss", "q2_loss", "policy_loss", "alpha_task_loss", "alpha_param_loss")
# state_dict keys of checkpoints from before the temperatures were named task and param.
RENAMED_STATE_KEYS = {"log_alpha_s": "log_alpha_task", "log_alpha_p": "log_alpha_param"}


class HybridSAC:
    """MAPLE's learner: act with the hierarchical policy, update from replay batches.

    `update` computes exactly the losses of `maple_rl.learner.losses`, faster (in bf16, up to its
    rounding), with either kernels. tests/test_learner.py holds it to the fp32 reference built from
    them (`reference.ReferenceHybridSAC`):
    test_fp32_losses_and_gradients_match_the_reference (losses and each network's gradients, one
    update), test_fp32_updates_match_the_reference_step_for_step (losses and weights over three
    updates) and test_bf16_losses_and_gradients_stay_close_to_the_fp32_reference (the bf16 tolerance).
    The constructor changes no process-wide setting (threads, allocator): the trainer's setup does.
    """

    def __init__(
        self,
        obs_dim: int,
        num_primitives: int,
        param_dim: int,
        config: SACConfig | None = None,
        device: str | torch.device = "cpu",
    ) -> None:
        if obs_dim < 1 or num_primitives < 1 or param_dim < 1:
            raise ValueError(
                f"HybridSAC needs obs_dim, num_primitives and param_dim >= 1, "
                f"got {obs_dim}, {num_primitives}, {param_dim}"
            )
        self.config = config = config or SACConfig()
        self.obs_dim, self.num_primitives, self.param_dim = obs_dim, num_primitives, param_dim
        self.device = torch.device(device)
        self.bf16 = use_bf16(config.precision, self.device)
        compute_dtype = torch.bfloat16 if self.bf16 else torch.float32
        self.kernels = select_kernels(config.kernels, self.device, compute_dtype)
        K, P, H, L = num_primitives, param_dim, config.hidden_size, config.num_layers
        network = self.kernels.network
        self.task_policy = network(1, obs_dim, K, H, L, 1e-3).to(self.device)
        self.param_policy = network(K, obs_dim, 2 * P, H, L, 1e-3).to(self.device)
        self.q = network(2, obs_dim + K + P, 1, H, L, 3e-3).to(self.device)
        self.q_target = network(2, obs_dim + K + P, 1, H, L, 3e-3).to(self.device)
        self.q_target.load_state_dict(self.q.state_dict())
        self.q_target.requires_grad_(False)
        self.log_alpha_task = torch.zeros((), device=self.device, requires_grad=True)
        self.log_alpha_param = torch.zeros((), device=self.device, requires_grad=True)
        parameters = [
            *self.task_policy.parameters(),
            *self.param_policy.parameters(),
            *self.q.parameters(),
            self.log_alpha_task,
            self.log_alpha_param,
        ]
        self.optimizer = torch.optim.Adam(parameters, lr=config.lr, fused=True)
        self._watch_optimizer()
        self.one_hots = torch.eye(K, device=self.device)
        # Own RNG for acting and update noise, seeded from torch's global one (torch.manual_seed rules).
        self.generator = torch.Generator(device=self.device)
        self.generator.manual_seed(int(torch.randint(0, 2**62, ()).item()))
        if config.compile:
            for network in (self.task_policy, self.param_policy, self.q, self.q_target):
                network.compile()
        self.set_epoch(0)

    def _watch_optimizer(self) -> None:
        self.kernels.watch_optimizer(self.optimizer, (self.task_policy, self.param_policy, self.q))

    def __setstate__(self, state: dict) -> None:
        """A copy's or an unpickled learner's state; its optimizer comes without step hooks: hook again."""
        self.__dict__.update(state)
        self._watch_optimizer()

    # ---------------------------------------------------------------- schedule
    def set_epoch(self, epoch: int) -> None:
        """Set the entropy targets for this epoch (high-entropy phase: epochs 1 to the switch epoch + 1)."""
        self.epoch = epoch
        self.target_entropy_task, self.target_entropy_param = entropy_targets(
            self.config, self.num_primitives, self.param_dim, epoch
        )

    # ---------------------------------------------------------------- policy outputs
    def _task_log_probs(self, obs: Tensor) -> Tensor:
        """(B, K) log pi(k | s) for acting, fp32."""
        return log_probs_from_logits(self.task_policy.act_outputs(obs)[0])

    def _rows_by_head(self, k: Tensor) -> list[Tensor]:
        """For each head, the rows i with k[i] == head."""
        counts = torch.bincount(k, minlength=self.num_primitives).tolist()
        return list(torch.argsort(k).split(counts))

    # ---------------------------------------------------------------- acting
    @torch.no_grad()
    @one_thread()
    def act(
        self, obs: np.ndarray, deterministic: bool = False
    ) -> tuple[int | np.ndarray, np.ndarray, np.ndarray]:
        """(k, x, probs) for obs of shape (obs_dim,), or batched (N,), (N, P), (N, K) for (N, obs_dim).

        Stochastic: k ~ pi(. | s), x ~ pi_param(. | s, k). Deterministic: argmax primitive, tanh(mean).
        Runs on one torch thread (`threads.one_thread`).
        """
        obs_t = torch.as_tensor(np.asarray(obs, np.float32), device=self.device)
        single = obs_t.dim() == 1
        obs_t = obs_t.reshape(1, -1) if single else obs_t
        if obs_t.dim() != 2 or obs_t.shape[1] != self.obs_dim:
            raise ValueError(
                f"act expects obs of shape ({self.obs_dim},) or (N, {self.obs_dim}), got {tuple(obs_t.shape)}"
            )
        probs = self._task_log_probs(obs_t).exp()
        if deterministic:
            k = probs.argmax(dim=-1)
        else:
            k = torch.multinomial(probs, 1, generator=self.generator).squeeze(-1)
        if single:  # only the chosen head
            mean, log_std = split_gaussian(self.param_policy.act_outputs(obs_t, member=int(k[0])))
        else:
            mean, log_std = split_gaussian(self.param_policy.act_outputs(obs_t))
            rows = torch.arange(len(obs_t), device=self.device)
            mean, log_std = mean[k, rows], log_std[k, rows]
        if not deterministic:
            mean = mean + log_std.exp() * torch.randn(
                mean.shape, device=self.device, generator=self.generator
            )
        k_np, x_np, probs_np = k.cpu().numpy(), torch.tanh(mean).cpu().numpy(), probs.cpu().numpy()
        if single:
            return int(k_np[0]), x_np[0], probs_np[0]
        return k_np, x_np, probs_np

    # ---------------------------------------------------------------- losses
    def compute_losses(self, batch: Batch, noise: UpdateNoise | None = None) -> dict[str, Tensor]:
        """All losses and logged statistics of one update, from one forward pass (scalar tensors)."""
        K, B = self.num_primitives, len(batch.obs)
        if noise is None:
            noise = UpdateNoise.sample(B, K, self.param_dim, self.device, self.generator)
        alpha_task, alpha_param = self.log_alpha_task.exp().detach(), self.log_alpha_param.exp().detach()

        # The policy on s (with gradients) and, in the same matmuls, what the target needs on s'
        # (without): the task policy, then only the sampled head k'_i of each row.
        logits, (next_logits,) = self.task_policy.forward_with_constants(batch.obs, [batch.next_obs])
        log_pi_task = log_probs_from_logits(logits[0]).T  # (K, B)
        next_log_probs = log_probs_from_logits(next_logits)
        next_k = (next_log_probs + noise.next_gumbel).argmax(dim=-1)  # k' ~ pi(. | s')
        next_rows = self._rows_by_head(next_k)
        heads, next_heads = self.param_policy.forward_with_constants(
            batch.obs, [batch.next_obs[rows] for rows in next_rows]
        )

        # Q target from the one sampled (k', x') ~ pi(. | s').
        with torch.no_grad():
            next_output = torch.empty(B, 2 * self.param_dim, device=self.device)
            for rows, output in zip(next_rows, next_heads, strict=True):
                next_output[rows] = output
            next_x, next_log_pi_param = self.kernels.tanh_gaussian(next_output, noise.next_eps)
            next_log_pi_task = next_log_probs.gather(-1, next_k[:, None]).squeeze(-1)
            next_input = q_input(batch.next_obs, self.one_hots[next_k], next_x)
            next_q = self.q_target(next_input).min(dim=0).values.squeeze(-1)
            soft_value = next_q - alpha_param * next_log_pi_param - alpha_task * next_log_pi_task
            q_target = batch.reward + self.config.gamma * (1.0 - batch.terminal) * soft_value

        # Critics on the replayed actions.
        q_pred = self.q(q_input(batch.obs, self.one_hots[batch.k], batch.x)).squeeze(-1)  # (2, B)
        q1_loss = (q_pred[0] - q_target).square().mean()
        q2_loss = (q_pred[1] - q_target).square().mean()

        # Policy: all K heads at once, one reparameterised x_k each, scored by the frozen critics.
        policy_loss, expected_log_pi_task, expected_log_pi_param = self.kernels.policy_objective(
            self.q, heads, log_pi_task, noise.policy_eps, batch.obs, self.one_hots, alpha_task, alpha_param
        )

        # Temperatures: pi-weighted expectations over primitives (without gradients).
        alpha_task_loss = -self.log_alpha_task * (expected_log_pi_task + self.target_entropy_task).detach()
        alpha_param_loss = (
            -self.log_alpha_param * (expected_log_pi_param + self.target_entropy_param).detach()
        )
        return {
            "q1_loss": q1_loss,
            "q2_loss": q2_loss,
            "policy_loss": policy_loss,
            "alpha_task_loss": alpha_task_loss,
            "alpha_param_loss": alpha_param_loss,
            "alpha_task": alpha_task,
            "alpha_param": alpha_param,
            "entropy_task": -expected_log_pi_task,
            "entropy_param": -expected_log_pi_param,
            "q_mean": q_pred.detach().mean(),
        }

    # ---------------------------------------------------------------- update
    def update(self, batch: Batch, noise: UpdateNoise | None = None) -> dict[str, float]:
        """One gradient step on every network and temperature, then the Polyak target update."""
        losses = self.compute_losses(batch, noise)
        self.optimizer.zero_grad(set_to_none=True)
        sum(losses[key] for key in LOSS_KEYS).backward()
        self.optimizer.step()
        with torch.no_grad():
            torch._foreach_lerp_(list(self.q_target.parameters()), list(self.q.parameters()), self.config.tau)
        return dict(
            zip(losses, torch.stack([value.detach() for value in losses.values()]).tolist(), strict=True)
        )

    # ---------------------------------------------------------------- checkpoints
    def state_dict(self) -> dict:
        """Networks, targets, optimizer, temperatures, RNG and epoch."""
        return {
            "dims": (self.obs_dim, self.num_primitives, self.param_dim),
            "task_policy": self.task_policy.state_dict(),
            "param_policy": self.param_policy.state_dict(),
            "q": self.q.state_dict(),
            "q_target": self.q_target.state_dict(),
            "log_alpha_task": self.log_alpha_task.detach().clone(),
            "log_alpha_param": self.log_alpha_param.detach().clone(),
            "optimizer": self.optimizer.state_dict(),
            "generator": self.generator.get_state(),
            "epoch": self.epoch,
        }

    def load_state_dict(self, state: dict) -> None:
        """Restore everything state_dict saved (older checkpoints' keys renamed); the dimensions must
        match this learner's."""
        state = {RENAMED_STATE_KEYS.get(key, key): value for key, value in state.items()}
        dims = (self.obs_dim, self.num_primitives, self.param_dim)
        if tuple(state["dims"]) != dims:
            raise ValueError(
                f"checkpoint is for (obs_dim, K, P) = {tuple(state['dims'])}, this learner is {dims}"
            )
        try:
            for name in ("task_policy", "param_policy", "q", "q_target"):
                getattr(self, name).load_state_dict(state[name])
        except RuntimeError as err:
            raise ValueError(f"checkpoint networks do not match sac.hidden_size/num_layers: {err}") from err
        with torch.no_grad():
            self.log_alpha_task.copy_(state["log_alpha_task"])
            self.log_alpha_param.copy_(state["log_alpha_param"])
        self.optimizer.load_state_dict(state["optimizer"])
        self.generator.set_state(state["generator"])
        self.set_epoch(state["epoch"])


def select_kernels(name: str, device: torch.device, compute_dtype: torch.dtype) -> PlainKernels:
    """`sac.kernels` resolved for a device: "auto" is `learner.cpu`'s machinery on a CPU and plain torch
    ops elsewhere, "plain" plain torch ops everywhere."""
    if name == "auto" and device.type == "cpu":
        return CpuKernels(compute_dtype)
    return PlainKernels(compute_dtype)
