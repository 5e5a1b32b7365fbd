"""Hybrid SAC: agreement with the fp32 reference, learning, entropy schedule, K = 1, checkpoints, acting.

The reference (`learner/reference.py`) steps the losses of `learner/losses.py`, the learner's definition
(docs/algorithm.md); the agreement tests hold the optimized `HybridSAC` to it.
"""

import copy
import io
import math
import os

import numpy as np
import pytest
import torch

from maple_rl.learner import Batch, HybridSAC, ReplayBuffer, SACConfig, UpdateNoise, sac
from maple_rl.learner.cpu import policy_objective, stacked
from maple_rl.learner.cpu.cpuinfo import BF16_OVERRIDE, ISA_FLAGS, cpu_has_bf16, cpu_info
from maple_rl.learner.cpu.kernels import CpuKernels
from maple_rl.learner.cpu.policy_objective import PolicyObjective, tanh_gaussian_sample
from maple_rl.learner.cpu.relu import relu_backward_, relu_masked_rows, scalar_output
from maple_rl.learner.cpu.stacked import FusedStackedMLP, StackedMLPFunction
from maple_rl.learner.cpu.threads import one_thread, resolve_threads
from maple_rl.learner.cpu.weight_cache import MemberWeights
from maple_rl.learner.kernels import PlainKernels
from maple_rl.learner.networks import StackedMLP, split_gaussian, tanh_gaussian_log_prob
from maple_rl.learner.reference import ReferenceHybridSAC
from maple_rl.learner.sac import LOSS_KEYS, RENAMED_STATE_KEYS, select_kernels
from maple_rl.learner.thread_invariance import update_is_thread_invariant

OBS_DIM, K, P, BATCH = 21, 5, 7, 256  # MAPLE's Lift sizes, a smaller batch and width for speed
NETWORK_LOSSES = {
    "task_policy": ("policy_loss",),
    "param_policy": ("policy_loss",),
    "q": ("q1_loss", "q2_loss"),
}


@pytest.fixture(autouse=True)
def single_torch_thread():
    torch.set_num_threads(1)


def random_batch(seed: int, num_primitives: int = K, batch_size: int = BATCH) -> Batch:
    """A batch of arbitrary transitions (10 % terminal)."""
    g = torch.Generator().manual_seed(seed)
    return Batch(
        obs=torch.randn(batch_size, OBS_DIM, generator=g),
        k=torch.randint(0, num_primitives, (batch_size,), generator=g),
        x=torch.rand(batch_size, P, generator=g) * 2 - 1,
        reward=torch.randn(batch_size, generator=g) * 3,
        next_obs=torch.randn(batch_size, OBS_DIM, generator=g),
        terminal=(torch.rand(batch_size, generator=g) < 0.1).float(),
    )


def fixed_noise(seed: int, num_primitives: int = K, batch_size: int = BATCH) -> UpdateNoise:
    return UpdateNoise.sample(
        batch_size, num_primitives, P, torch.device("cpu"), torch.Generator().manual_seed(seed)
    )


def make_agent(precision: str, seed: int = 0, **overrides) -> HybridSAC:
    torch.manual_seed(seed)
    return HybridSAC(OBS_DIM, K, P, SACConfig(precision=precision, hidden_size=128, **overrides))


def reference_gradients(reference: ReferenceHybridSAC, losses: dict) -> dict[str, list[torch.Tensor]]:
    """Each network's gradient of its own losses, in StackedMLP layout."""
    grads = {}
    for network, names in NETWORK_LOSSES.items():
        for optimizer in reference.optimizers.values():
            optimizer.zero_grad()
        sum(losses[name] for name in names).backward(retain_graph=True)
        grads[network] = reference.stacked(network, grad=True)
    return grads


def compare_with_reference(
    precision: str, seed: int, kernels: str = "auto"
) -> tuple[dict[str, float], dict[str, float]]:
    """(relative loss errors, per-network gradient cosine similarities) of one update's losses.

    Compared after 20 fp32 updates at a high learning rate: at initialisation Q outputs are about 1e-3,
    which would hide bf16 rounding of Q values behind the rewards.
    """
    trained = make_agent("fp32", seed, lr=1e-3)
    for step in range(20):
        trained.update(random_batch(100 + step))
    agent = make_agent(precision, seed, kernels=kernels)
    agent.load_state_dict(trained.state_dict())
    agent.set_epoch(300)  # non-zero parameter entropy target, so the alpha_param loss is not trivially 0
    with torch.no_grad():  # non-zero temperatures
        agent.log_alpha_task.fill_(-0.7)
        agent.log_alpha_param.fill_(0.4)
    reference = ReferenceHybridSAC(agent)
    batch, noise = random_batch(seed), fixed_noise(seed)
    ours = agent.compute_losses(batch, noise)
    theirs = reference.compute_losses(batch, noise)
    agent.optimizer.zero_grad()
    sum(ours[name] for name in LOSS_KEYS).backward()
    loss_errors = {
        name: abs(ours[name].item() - theirs[name].item()) / max(abs(theirs[name].item()), 1e-6)
        for name in LOSS_KEYS
    }
    cosines = {}
    for network, grads in reference_gradients(reference, theirs).items():
        mine = torch.cat([p.grad.flatten() for p in getattr(agent, network).parameters()])
        ref = torch.cat([g.flatten() for g in grads])
        cosines[network] = torch.nn.functional.cosine_similarity(mine, ref, dim=0).item()
        if precision == "fp32":
            torch.testing.assert_close(mine, ref, rtol=1e-4, atol=1e-6 * ref.abs().max().item())
    for name in ("log_alpha_task", "log_alpha_param"):
        getattr(reference, name).grad = None
    theirs["alpha_task_loss"].backward()
    theirs["alpha_param_loss"].backward()
    torch.testing.assert_close(agent.log_alpha_task.grad, reference.log_alpha_task.grad, rtol=1e-3, atol=1e-7)
    torch.testing.assert_close(
        agent.log_alpha_param.grad, reference.log_alpha_param.grad, rtol=1e-3, atol=1e-7
    )
    return loss_errors, cosines


@pytest.mark.parametrize("kernels", ["auto", "plain"])  # the CPU machinery; plain torch ops
def test_fp32_losses_and_gradients_match_the_reference(kernels):
    """One update's five losses and each network's gradients equal those of learner/losses.py (fp32)."""
    loss_errors, cosines = compare_with_reference("fp32", seed=0, kernels=kernels)
    assert max(loss_errors.values()) < 1e-6, loss_errors
    assert min(cosines.values()) > 0.999999, cosines


@pytest.mark.skipif(not cpu_has_bf16(), reason="needs a CPU with bf16 units (AMX-BF16 or AVX512-BF16)")
def test_bf16_losses_and_gradients_stay_close_to_the_fp32_reference():
    """In bf16 the losses of learner/losses.py hold within the documented tolerance."""
    # Documented bf16 tolerance: losses within 5e-4 relative, each network's gradient cosine >= 0.9999
    # (measured over seeds 0-2: losses within 8e-5, cosines >= 0.99997).
    loss_errors, cosines = compare_with_reference("bf16", seed=1)
    assert max(loss_errors.values()) < 5e-4, loss_errors
    assert min(cosines.values()) >= 0.9999, cosines


def test_plain_bf16_autocast_stays_close_to_the_fp32_reference(monkeypatch):
    """The plain kernels' bf16 (torch.autocast, as on a GPU) within the same tolerance as the CPU's."""
    # Without bf16 units torch still computes bf16 matmuls, slowly; only the hardware check refuses them.
    monkeypatch.setattr(sac, "use_bf16", lambda precision, device: precision == "bf16")
    loss_errors, cosines = compare_with_reference("bf16", seed=1, kernels="plain")
    assert max(loss_errors.values()) < 5e-4, loss_errors
    assert min(cosines.values()) >= 0.9999, cosines


def test_without_bf16_units_auto_is_fp32_and_bf16_is_a_clear_error(monkeypatch):
    # The AVX2-only CPU's path, forced on any CPU: "auto" trains in fp32, "bf16" names what to use.
    monkeypatch.setenv(BF16_OVERRIDE, "0")
    assert not cpu_has_bf16() and cpu_info()["cpu_bf16"] is False
    assert not make_agent("auto").bf16
    with pytest.raises(ValueError, match="use 'auto' .* or 'fp32'"):
        make_agent("bf16")


def test_cpu_info_names_the_cpu_and_its_instruction_set():
    info = cpu_info()
    assert info["cpu_model"] and info["cpu_isa"] in (*ISA_FLAGS, "other")


@pytest.mark.parametrize("kernels", ["auto", "plain"])
def test_fp32_updates_match_the_reference_step_for_step(kernels):
    """Three updates of HybridSAC and of the reference on learner/losses.py: same losses, same weights."""
    agent = make_agent("fp32", seed=2, kernels=kernels)
    reference = ReferenceHybridSAC(agent)
    for step in range(3):
        batch, noise = random_batch(10 + step), fixed_noise(20 + step)
        ours, theirs = agent.update(batch, noise), reference.update(batch, noise)
        for name in LOSS_KEYS:
            assert ours[name] == pytest.approx(theirs[name], rel=1e-5, abs=1e-7), (step, name)
    for network in ("task_policy", "param_policy", "q", "q_target"):
        for mine, ref in zip(getattr(agent, network).parameters(), reference.stacked(network), strict=True):
            torch.testing.assert_close(mine, ref, rtol=1e-5, atol=1e-7)
    torch.testing.assert_close(agent.log_alpha_task, reference.log_alpha_task.detach())
    torch.testing.assert_close(agent.log_alpha_param, reference.log_alpha_param.detach())


def test_plain_kernels_touch_nothing_of_the_cpu_machinery(monkeypatch):
    # sac.kernels=plain, and "auto" on every device but the CPU: plain torch ops, correct anywhere.
    def refuse(*_args, **_kwargs):
        raise AssertionError("the plain kernels called the CPU machinery")

    monkeypatch.setattr(stacked, "linear", refuse)
    monkeypatch.setattr(stacked.StackedMLPFunction, "apply", refuse)
    monkeypatch.setattr(policy_objective, "_numba_kernels", refuse)
    with pytest.raises(AssertionError, match="CPU machinery"):  # the patches reach the CPU kernels
        make_agent("fp32").update(random_batch(0))
    agent = make_agent("fp32", kernels="plain")
    assert type(agent.kernels) is PlainKernels and type(agent.q) is StackedMLP
    stats = agent.update(random_batch(0))
    assert all(math.isfinite(value) for value in stats.values()), stats
    agent.act(np.zeros(OBS_DIM, np.float32))
    agent.act(np.zeros((3, OBS_DIM), np.float32), deterministic=True)
    assert type(select_kernels("auto", torch.device("cuda"), torch.float32)) is PlainKernels
    assert type(select_kernels("auto", torch.device("cpu"), torch.float32)) is CpuKernels
    assert type(select_kernels("plain", torch.device("cpu"), torch.float32)) is PlainKernels


def test_compiled_networks_give_the_same_updates():
    # sac.compile=true: torch.compile traces the stacked networks (inductor picks the kernels). It is
    # slower than the eager update on the project CPUs, but must compute the same thing.
    eager, compiled = make_agent("fp32", seed=3), make_agent("fp32", seed=3, compile=True)
    for step in range(2):
        batch, noise = random_batch(30 + step), fixed_noise(40 + step)
        ours, theirs = compiled.update(batch, noise), eager.update(batch, noise)
        for name in LOSS_KEYS:
            assert ours[name] == pytest.approx(theirs[name], rel=1e-5, abs=1e-7), (step, name)
    for mine, ref in zip(compiled.q.parameters(), eager.q.parameters(), strict=True):
        torch.testing.assert_close(mine, ref, rtol=1e-5, atol=1e-7)


def goal_bandit_reward(goal: np.ndarray, k: np.ndarray, x: np.ndarray, rewarded: int) -> np.ndarray:
    """Primitive `rewarded` earns 1 - |x[:2] - goal|, every other primitive 0."""
    return np.where(k == rewarded, 1.0 - np.linalg.norm(x[:, :2] - goal, axis=1), 0.0)


@pytest.mark.parametrize("num_primitives", [2, 1])
def test_agent_learns_a_parameterised_contextual_bandit(num_primitives):
    # Observe a goal g in [-1, 1]^2; the last primitive with x[:2] = g earns 1, the others 0. One-step
    # episodes (terminal). K = 1 is plain SAC on the same problem.
    torch.manual_seed(0)
    rng = np.random.default_rng(0)
    rewarded, obs_dim, param_dim = num_primitives - 1, 2, 3
    # fp32: at this width bf16 casts cost more than they save (bf16 agreement is tested above).
    config = SACConfig(hidden_size=64, lr=3e-3, batch_size=128, entropy_switch_epoch=-1, precision="fp32")
    agent = HybridSAC(obs_dim, num_primitives, param_dim, config)
    replay = ReplayBuffer(20_000, obs_dim, param_dim, seed=0)
    for _ in range(500):
        goal = rng.uniform(-1, 1, (8, obs_dim)).astype(np.float32)
        k, x, _ = agent.act(goal)
        replay.add(goal, k, x, goal_bandit_reward(goal, k, x, rewarded), goal, np.ones(8))
        if len(replay) >= 256:
            agent.update(replay.sample(config.batch_size))
    goal = rng.uniform(-1, 1, (500, obs_dim)).astype(np.float32)
    k, x, _ = agent.act(goal, deterministic=True)
    reward = goal_bandit_reward(goal, k, x, rewarded)
    assert (k == rewarded).mean() > 0.95
    assert reward.mean() > 0.8, reward.mean()  # a random policy gets about 0 (K=2) or -0.2 (K=1)


def test_update_noise_samples_the_target_primitive_from_the_task_policy():
    # k' = argmax(log pi + Gumbel) must be distributed as pi: the Gumbel-max trick, checked by counting.
    generator = torch.Generator().manual_seed(4)
    noise = UpdateNoise.sample(200_000, 3, 2, torch.device("cpu"), generator)
    assert abs(noise.next_gumbel.mean().item() - 0.5772) < 0.01  # Euler-Mascheroni
    assert abs(noise.next_gumbel.var().item() - math.pi**2 / 6) < 0.02
    probs = torch.tensor([0.6, 0.3, 0.1])
    counts = torch.bincount((probs.log() + noise.next_gumbel).argmax(-1), minlength=3)
    torch.testing.assert_close(counts / counts.sum(), probs, rtol=0, atol=0.005)


def test_entropy_schedule_switches_after_the_configured_epoch():
    # The original trainer sets the targets at the end of an epoch: epoch 0 trains with the later
    # ones, epochs 1-201 with the initial ones (end_epoch(e) for e <= 200), then the later ones again.
    agent = make_agent("fp32")
    for epoch in (1, 201):
        agent.set_epoch(epoch)
        assert agent.target_entropy_task == pytest.approx(0.97 * math.log(K))
        assert agent.target_entropy_param == 0.0
    for epoch in (0, 202):
        agent.set_epoch(epoch)
        assert agent.target_entropy_task == pytest.approx(0.5 * math.log(K))
        assert agent.target_entropy_param == -P
    thesis = make_agent("fp32", entropy_switch_epoch=-1)
    assert (thesis.target_entropy_task, thesis.target_entropy_param) == (pytest.approx(0.5 * math.log(K)), -P)


def test_single_primitive_degenerates_to_flat_sac():
    torch.manual_seed(3)
    agent = HybridSAC(OBS_DIM, 1, P, SACConfig(precision="fp32", hidden_size=64))
    batch, noise = random_batch(4, num_primitives=1), fixed_noise(5, num_primitives=1)
    losses = agent.compute_losses(batch, noise)
    # Flat SAC's actor loss, written out: mean(alpha_param log pi(x|s) - min Q(s, x)), x reparameterised.
    mean, log_std = split_gaussian(agent.param_policy(batch.obs)[0])
    pre_tanh = mean + log_std.exp() * noise.policy_eps[0]
    log_pi = tanh_gaussian_log_prob(noise.policy_eps[0], log_std, pre_tanh)
    q_in = torch.cat([batch.obs, torch.ones(BATCH, 1), torch.tanh(pre_tanh)], dim=-1)
    flat_loss = (log_pi - agent.q(q_in).min(dim=0).values.squeeze(-1)).mean()  # alpha_param = 1 at start
    assert losses["policy_loss"].item() == pytest.approx(flat_loss.item(), rel=1e-6)
    assert losses["alpha_task_loss"].item() == 0.0 and losses["entropy_task"].item() == 0.0
    for step in range(5):
        stats = agent.update(random_batch(step, num_primitives=1))
        assert all(math.isfinite(value) for value in stats.values()), stats
        assert stats["alpha_task"] == 1.0 and stats["alpha_task_loss"] == 0.0
    k, x, probs = agent.act(np.zeros(OBS_DIM))
    assert k == 0 and probs.tolist() == [1.0] and x.shape == (P,)


def test_state_dict_round_trip_gives_identical_acting_and_next_update():
    agent = make_agent("auto", seed=4)
    for step in range(2):
        agent.update(random_batch(step))
    agent.set_epoch(7)
    buffer = io.BytesIO()
    torch.save(agent.state_dict(), buffer)
    buffer.seek(0)
    restored = make_agent("auto", seed=5)
    restored.load_state_dict(torch.load(buffer, weights_only=False))
    assert restored.epoch == 7
    obs = np.random.default_rng(0).normal(size=(4, OBS_DIM)).astype(np.float32)
    for a, b in zip(agent.act(obs), restored.act(obs), strict=True):
        np.testing.assert_array_equal(a, b)
    batch = random_batch(9)
    assert agent.update(batch) == restored.update(batch)  # same generator state, so the same noise
    for mine, theirs in zip(agent.param_policy.parameters(), restored.param_policy.parameters(), strict=True):
        torch.testing.assert_close(mine, theirs, rtol=0, atol=0)
    with pytest.raises(ValueError, match="obs_dim"):
        HybridSAC(OBS_DIM + 1, K, P, SACConfig(hidden_size=128)).load_state_dict(agent.state_dict())


def test_checkpoints_of_older_versions_load():
    # Before the temperatures were named task and param, a state_dict held log_alpha_s and log_alpha_p.
    agent = make_agent("fp32", seed=4)
    with torch.no_grad():
        agent.log_alpha_task.fill_(-0.7)
        agent.log_alpha_param.fill_(0.4)
    older_names = {new: old for old, new in RENAMED_STATE_KEYS.items()}
    older = {older_names.get(key, key): value for key, value in agent.state_dict().items()}
    assert {"log_alpha_s", "log_alpha_p"} <= set(older) and "log_alpha_task" not in older
    restored = make_agent("fp32", seed=5)
    restored.load_state_dict(older)
    assert (restored.log_alpha_task.item(), restored.log_alpha_param.item()) == pytest.approx((-0.7, 0.4))
    for mine, theirs in zip(agent.q.parameters(), restored.q.parameters(), strict=True):
        assert torch.equal(mine, theirs)


def test_act_shapes_and_deterministic_choice():
    agent = make_agent("fp32")
    k, x, probs = agent.act(np.zeros(OBS_DIM, np.float32))
    assert isinstance(k, int) and 0 <= k < K and x.shape == (P,) and probs.shape == (K,)
    assert x.dtype == np.float32 and probs.dtype == np.float32 and probs.sum() == pytest.approx(1.0)
    obs = np.random.default_rng(1).normal(size=(6, OBS_DIM))
    k, x, probs = agent.act(obs, deterministic=True)
    assert k.shape == (6,) and x.shape == (6, P) and probs.shape == (6, K)
    np.testing.assert_array_equal(k, probs.argmax(axis=1))
    mean, _ = split_gaussian(agent.param_policy(torch.as_tensor(obs, dtype=torch.float32)))
    np.testing.assert_allclose(x, torch.tanh(mean[k, np.arange(6)]).detach().numpy(), rtol=1e-6)
    for row in range(6):  # one observation runs only its chosen head: the same action as in a batch
        k_row, x_row, probs_row = agent.act(obs[row], deterministic=True)
        assert k_row == k[row]
        np.testing.assert_allclose(x_row, x[row], rtol=1e-5, atol=1e-8)  # 1 row vs 6: other kernels
        np.testing.assert_allclose(probs_row, probs[row], rtol=1e-5)
    _, x_sampled, _ = agent.act(obs)
    assert np.abs(x_sampled).max() <= 1.0 and not np.allclose(x_sampled, x)
    with pytest.raises(ValueError, match="obs of shape"):
        agent.act(np.zeros(OBS_DIM + 1))


def test_bad_config_is_rejected_with_a_clear_message():
    with pytest.raises(ValueError, match="precision"):
        SACConfig(precision="fp16")
    with pytest.raises(ValueError, match="hidden_size"):
        SACConfig(hidden_size=0)


def test_cached_compute_weights_follow_every_change_of_the_parameters():
    # StackedMLP casts its weights once per weight version: a stale cast would silently train on old
    # weights, so every way the weights change must reach the networks' outputs.
    agent = make_agent("bf16" if cpu_has_bf16() else "fp32")
    obs = random_batch(3).obs
    state = copy.deepcopy(agent.state_dict())

    def outputs_and_rebuilt() -> tuple[list[torch.Tensor], list[torch.Tensor]]:
        with torch.no_grad():
            cached = [agent.task_policy(obs), agent.param_policy(obs)]
            agent.task_policy.weights_changed(), agent.param_policy.weights_changed()
            return cached, [agent.task_policy(obs), agent.param_policy(obs)]

    before, _ = outputs_and_rebuilt()
    losses = agent.compute_losses(random_batch(4))  # a step of the user's own, not through update()
    agent.optimizer.zero_grad()
    sum(losses[key] for key in LOSS_KEYS).backward()
    agent.optimizer.step()
    with torch.no_grad():
        agent.param_policy.weights[1].mul_(1.5)  # an in-place write
    after, rebuilt = outputs_and_rebuilt()
    assert all(torch.equal(a, b) for a, b in zip(after, rebuilt, strict=True))
    assert not any(torch.equal(a, b) for a, b in zip(after, before, strict=True))
    agent.load_state_dict(state)
    restored, _ = outputs_and_rebuilt()
    assert all(torch.equal(a, b) for a, b in zip(restored, before, strict=True))
    copied = copy.deepcopy(agent)  # a copy's optimizer steps reach the copy's cached weights
    invalidations = copied.q.weight_cache.invalidations
    copied.update(random_batch(5))
    assert copied.q.weight_cache.invalidations == invalidations + 1
    agent = copied
    after, rebuilt = outputs_and_rebuilt()
    assert all(torch.equal(a, b) for a, b in zip(after, rebuilt, strict=True))
    assert not any(torch.equal(a, b) for a, b in zip(after, restored, strict=True))


@pytest.mark.parametrize("shared_input", [True, False])
def test_stacked_mlp_hand_written_backward_matches_finite_differences(shared_input):
    # fp64 gradcheck of the one-node forward/backward: weights, biases and inputs, trainable or frozen.
    torch.manual_seed(0)
    net = FusedStackedMLP(3, 5, 4, 8, 2, 0.5, torch.float64).double()
    for param in net.parameters():
        param.data.normal_()
    shape = (6, 5) if shared_input else (3, 6, 5)
    x = torch.randn(*shape, dtype=torch.float64, requires_grad=True)
    params = list(net.parameters())
    apply = lambda x, *ps: StackedMLPFunction.apply(x, MemberWeights(ps, torch.float64), None, *ps)  # noqa: E731
    assert torch.autograd.gradcheck(apply, (x, *params))
    assert torch.autograd.gradcheck(apply, (x.detach(), *params))
    assert torch.autograd.gradcheck(apply, (x, *[p.detach() for p in params]))


@pytest.mark.parametrize("network", [StackedMLP, FusedStackedMLP])
def test_constant_rows_ride_along_without_changing_outputs_or_gradients(network):
    # The target's rows evaluated in the policy's matmuls must not leak into its gradients.
    torch.manual_seed(3)
    net = network(3, 5, 4, 8, 2, 0.5, torch.float64).double()
    x = torch.randn(6, 5, dtype=torch.float64)
    constants = [torch.randn(rows, 5, dtype=torch.float64) for rows in (0, 2, 3)]
    out, constant_outputs = net.forward_with_constants(x, constants)
    (out.square().sum() + sum(c.sum() for c in constant_outputs)).backward()
    grads = [p.grad.clone() for p in net.parameters()]
    net.zero_grad()
    net(x).square().sum().backward()
    torch.testing.assert_close(out, net(x), rtol=1e-12, atol=1e-12)
    for got, expected in zip(grads, [p.grad for p in net.parameters()], strict=True):
        torch.testing.assert_close(got, expected, rtol=1e-12, atol=1e-12)
    for m, (constant, output) in enumerate(zip(constants, constant_outputs, strict=True)):
        assert not output.requires_grad
        torch.testing.assert_close(output, net.forward_member(m, constant), rtol=1e-12, atol=1e-12)


def test_frozen_critic_minimum_and_its_x_gradient_match_autograd(monkeypatch):
    # The CPU's minimum and x gradient without autograd against the plain network's, differentiated.
    monkeypatch.setattr(stacked, "CHUNK_ROWS", 3)  # 7 rows: chunks of 3, 3 and 1
    torch.manual_seed(1)
    plain = StackedMLP(2, 5, 1, 8, 2, 0.5, torch.float64).double()
    for param in plain.parameters():
        param.data.normal_()
    critic = FusedStackedMLP(2, 5, 1, 8, 2, 0.5, torch.float64).double()
    critic.load_state_dict(plain.state_dict())
    prefix, x = (
        torch.randn(7, 3, dtype=torch.float64),
        torch.randn(7, 2, dtype=torch.float64, requires_grad=True),
    )
    both = plain(torch.cat([prefix, x], -1))[..., 0]
    assert 0 < (both[0] < both[1]).sum() < 7  # each member gives the minimum of some rows
    expected = plain.frozen_min(prefix, x)
    torch.testing.assert_close(expected, both.min(0).values, rtol=0, atol=0)
    expected.sum().backward()
    assert all(param.grad is None for param in plain.parameters())  # frozen: x's gradient only
    expected_x_grad = x.grad
    values, x_grad = critic.frozen_min_with_x_grad(prefix, x)
    torch.testing.assert_close(values, expected, rtol=1e-12, atol=1e-12)
    torch.testing.assert_close(x_grad, expected_x_grad, rtol=1e-12, atol=1e-12)
    assert not values.requires_grad and all(param.grad is None for param in critic.parameters())


def plain_policy_objective(heads, log_pi_task, noise, q, q_x_grad, alpha_task, alpha_param):
    """The policy objective as autograd sees it in the reference, the critic's x gradient injected."""
    mean, log_std = split_gaussian(heads)
    pre_tanh = mean + log_std.exp() * noise
    log_pi_param = tanh_gaussian_log_prob(noise, log_std, pre_tanh)
    x = torch.tanh(pre_tanh)
    q_new = q + ((x - x.detach()) * q_x_grad).sum(-1)  # value q, gradient q_x_grad
    weights = log_pi_task.exp()
    loss = (weights * (alpha_param * log_pi_param + alpha_task * log_pi_task - q_new)).sum(0).mean()
    return loss, (weights * log_pi_task).sum(0).mean(), (weights * log_pi_param).sum(0).mean()


@pytest.mark.parametrize("dtype", [torch.float32, torch.float64])  # the numba passes; torch's formulas
def test_policy_objective_gradients_match_autograd_of_the_plain_loss(dtype):
    g = torch.Generator().manual_seed(3)
    heads = torch.randn(K, 64, 2 * P, generator=g, dtype=torch.float64) * 2
    heads[0, :4, P] = torch.tensor([-25.0, 3.0, -20.0, 2.0])  # log-std clamped, and at both bounds
    heads[1, :3, 0] = torch.tensor(
        [-30.0, 30.0, -60.0]
    )  # tanh saturated, past softplus's threshold, exp(-2u) inf
    log_pi_task = torch.log_softmax(torch.randn(K, 64, generator=g, dtype=torch.float64), 0)
    noise, q_x_grad = (torch.randn(K, 64, P, generator=g, dtype=torch.float64) for _ in range(2))
    q, alpha_task, alpha_param = torch.randn(K, 64, generator=g, dtype=torch.float64), 0.3, 0.7
    inputs = [heads.requires_grad_(), log_pi_task.requires_grad_()]
    expected = plain_policy_objective(*inputs, noise, q, q_x_grad, alpha_task, alpha_param)
    expected_grads = torch.autograd.grad(expected[0], inputs)
    ours = [t.detach().to(dtype).requires_grad_() for t in inputs]
    sample = tanh_gaussian_sample(ours[0].detach(), noise.to(dtype))
    got = PolicyObjective.apply(
        *ours,
        noise.to(dtype),
        sample,
        q.to(dtype),
        q_x_grad.to(dtype),
        torch.tensor(alpha_task, dtype=torch.float64),
        torch.tensor(alpha_param, dtype=torch.float64),
    )
    assert not got[1].requires_grad and not got[2].requires_grad
    got_grads = torch.autograd.grad(got[0], ours)
    tolerance = 1e-8 if dtype == torch.float64 else 2e-5  # d/du as 2 tanh(u), not via softplus
    for value, reference in [*zip(got, expected, strict=True), *zip(got_grads, expected_grads, strict=True)]:
        scale = reference.abs().max().item()
        torch.testing.assert_close(value.double(), reference.detach(), rtol=tolerance, atol=tolerance * scale)
    assert torch.equal(got_grads[0][0, :2, P], torch.zeros(2, dtype=dtype))  # no gradient where clamped


@pytest.mark.parametrize("dtype", [torch.bfloat16, torch.float32])
def test_relu_backward_kernels_equal_torchs_threshold_backward(dtype):
    # The numba passes (raw bits in bf16, values in fp32) against torch's kernels, which stay the
    # fallback for other layouts and dtypes (fp64 here).
    torch.manual_seed(2)
    activation = torch.randn(300, 40).relu().to(dtype)
    activation[0, :4] = torch.tensor([-0.0, 0.0, 1e-38, float("nan")])  # signed zero, subnormal, NaN
    grad = torch.randn(300, 40).to(dtype)
    expected = torch.ops.aten.threshold_backward(grad, activation, 0)
    bias_grad = torch.full((40,), 7.0)
    masked = relu_backward_(grad.clone(), activation, bias_grad)
    assert torch.equal(masked, expected)
    torch.testing.assert_close(bias_grad, expected.float().sum(0), rtol=1e-6, atol=1e-5)
    assert torch.equal(relu_backward_(grad.clone(), activation), expected)
    strided = relu_backward_(grad.T.contiguous().T, activation)  # not contiguous: torch's kernel
    assert torch.equal(strided, expected)
    rows = torch.tensor([5, 0, 299, 5])  # masks that read the activation through a row index
    rows_expected = torch.ops.aten.threshold_backward(grad[:4], activation[rows], 0)
    for compute in (dtype, torch.float64):  # the numba pass and torch's kernels
        masked = relu_backward_(grad[:4].to(compute), activation.to(compute), bias_grad, rows)
        assert torch.equal(masked, rows_expected.to(compute))
        torch.testing.assert_close(bias_grad, rows_expected.float().sum(0), rtol=1e-6, atol=1e-5)
    row, bias = torch.randn(40).to(dtype), torch.tensor([0.25]).to(dtype)
    row_expected = torch.ops.aten.threshold_backward(row.expand(4, 40), activation[rows], 0)
    out_expected = activation[1:].double() @ row.double() + 0.25  # row 0 holds the NaN
    for compute in (dtype, torch.float64):
        assert torch.equal(
            relu_masked_rows(activation.to(compute), rows, row.to(compute)), row_expected.to(compute)
        )
        out = scalar_output(activation.to(compute), row.to(compute), bias.to(compute))
        assert out.dtype == torch.promote_types(compute, torch.float32)
        torch.testing.assert_close(out[1:].double(), out_expected, rtol=1e-5, atol=1e-5)


@pytest.mark.skipif(not cpu_has_bf16() or len(os.sched_getaffinity(0)) < 2, reason="needs bf16 and 2 CPUs")
def test_bf16_update_is_bit_identical_at_one_and_two_threads():
    # What lets a pipelined run give up a thread while its collector explores and stay reproducible.
    agent = HybridSAC(OBS_DIM, K, P, SACConfig(batch_size=1024, precision="bf16"))
    rng_state, before = torch.get_rng_state(), [p.detach().clone() for p in agent.q.parameters()]
    assert update_is_thread_invariant(agent, (1, 2))
    assert torch.get_num_threads() == 1 and torch.equal(rng_state, torch.get_rng_state())
    assert all(torch.equal(a, b) for a, b in zip(before, agent.q.parameters(), strict=True))  # untouched


def test_acting_runs_on_one_thread_and_restores_the_learners_count(monkeypatch):
    # Acting between simulator steps must not wake a second thread (it waits for a busy CPU).
    agent = make_agent("fp32")
    seen = []
    monkeypatch.setattr(agent, "_task_log_probs", lambda *a: seen.append(torch.get_num_threads()) or 1 / 0)
    previous = torch.get_num_threads()
    try:
        torch.set_num_threads(2)
        with pytest.raises(ZeroDivisionError):
            agent.act(np.zeros(OBS_DIM, np.float32))
        assert seen == [1] and torch.get_num_threads() == 2  # restored after an error too
        with one_thread():
            assert torch.get_num_threads() == 1
        assert torch.get_num_threads() == 2
    finally:
        torch.set_num_threads(previous)


def test_auto_threads_follow_the_cpus_this_process_may_use():
    assert resolve_threads(3) == 3
    assert resolve_threads(0) == min(2, len(os.sched_getaffinity(0)))
