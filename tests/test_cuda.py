"""`--device cuda`: the learner on a GPU agrees with the CPU, and training learns and resumes there.

Skipped where torch sees no GPU (the CPU-only development machines); run on a GPU machine with
`pytest tests/test_cuda.py`.
"""

import csv
import dataclasses

import pytest
import torch

from maple_rl.learner import Batch, HybridSAC, SACConfig, UpdateNoise
from maple_rl.learner.sac import LOSS_KEYS
from maple_rl.training import apply_overrides, load_preset, train
from test_training_toy import TOY_CONFIG

pytestmark = pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")

OBS_DIM, K, P, BATCH = 21, 5, 7, 256


def on(device: str, batch: Batch, noise: UpdateNoise) -> tuple[Batch, UpdateNoise]:
    """The same batch and noise on `device`."""
    return (
        Batch(*(getattr(batch, field.name).to(device) for field in dataclasses.fields(Batch))),
        UpdateNoise(*(getattr(noise, field.name).to(device) for field in dataclasses.fields(UpdateNoise))),
    )


@pytest.fixture
def no_tf32():
    """fp32 matmuls on the GPU in full fp32 (torch's cuBLAS flag is not a plain attribute)."""
    before = torch.backends.cuda.matmul.allow_tf32
    torch.backends.cuda.matmul.allow_tf32 = False
    yield
    torch.backends.cuda.matmul.allow_tf32 = before


def test_fp32_updates_on_cuda_match_the_cpu(no_tf32):
    torch.manual_seed(0)
    config = SACConfig(batch_size=BATCH, precision="fp32")
    cpu_agent = HybridSAC(OBS_DIM, K, P, config, "cpu")
    gpu_agent = HybridSAC(OBS_DIM, K, P, config, "cuda")
    gpu_agent.load_state_dict(cpu_agent.state_dict())
    generator = torch.Generator().manual_seed(1)
    for step in range(3):
        batch = Batch(
            obs=torch.randn(BATCH, OBS_DIM, generator=generator),
            k=torch.randint(0, K, (BATCH,), generator=generator),
            x=torch.rand(BATCH, P, generator=generator) * 2 - 1,
            reward=torch.randn(BATCH, generator=generator),
            next_obs=torch.randn(BATCH, OBS_DIM, generator=generator),
            terminal=torch.zeros(BATCH),
        )
        noise = UpdateNoise.sample(BATCH, K, P, torch.device("cpu"), generator)
        ours, theirs = gpu_agent.update(*on("cuda", batch, noise)), cpu_agent.update(batch, noise)
        for name in LOSS_KEYS:
            assert ours[name] == pytest.approx(theirs[name], rel=1e-4, abs=1e-6), (step, name)
    for network in ("task_policy", "param_policy", "q"):
        pairs = zip(
            getattr(gpu_agent, network).parameters(), getattr(cpu_agent, network).parameters(), strict=True
        )
        for mine, ref in pairs:
            torch.testing.assert_close(mine.cpu(), ref, rtol=1e-4, atol=1e-6)


def test_training_on_cuda_learns_toy_point_and_resumes(tmp_path):
    config = apply_overrides(load_preset("smoke"), {**TOY_CONFIG, "device": "cuda", "sac.precision": "auto"})
    run_dir = train(config, out=tmp_path)
    with (run_dir / "progress.csv").open() as f:
        evaluations = [row for row in csv.DictReader(f) if row["eval/success_rate"]]
    success = [float(row["eval/success_rate"]) for row in evaluations]
    assert success[-1] >= 0.9, success
    extended = apply_overrides(config, {"epochs": "30"})
    assert train(extended, resume=run_dir) == run_dir
    with (run_dir / "progress.csv").open() as f:
        assert [int(row["epoch"]) for row in csv.DictReader(f)][-1] == 29
