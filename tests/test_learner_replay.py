"""Replay buffer: storage, wrap-around, sampling and checkpoint round trip."""

import os
import subprocess
import sys

import numpy as np
import pytest
import torch

from maple_rl.learner import ReplayBuffer

OBS_DIM, PARAM_DIM = 3, 2


def transition(i: int) -> tuple:
    """A transition whose every field encodes i, so its slot can be checked."""
    return (
        np.full(OBS_DIM, i),
        i % 4,
        np.full(PARAM_DIM, i / 10),
        float(i),
        np.full(OBS_DIM, -i),
        i % 2 == 0,
    )


def test_add_wraps_around_at_capacity_and_keeps_the_newest():
    replay = ReplayBuffer(capacity=5, obs_dim=OBS_DIM, param_dim=PARAM_DIM, seed=0)
    for i in range(7):
        replay.add(*transition(i))
    assert len(replay) == 5 and replay.pointer == 2
    # Slots 0 and 1 were overwritten by transitions 5 and 6.
    np.testing.assert_array_equal(replay.reward, [5, 6, 2, 3, 4])
    np.testing.assert_array_equal(replay.obs[:, 0], [5, 6, 2, 3, 4])
    np.testing.assert_array_equal(replay.next_obs[:, 0], [-5, -6, -2, -3, -4])
    np.testing.assert_array_equal(replay.k, [1, 2, 2, 3, 0])
    np.testing.assert_array_equal(replay.terminal, [0, 1, 1, 0, 1])


def test_batched_add_equals_single_adds():
    single = ReplayBuffer(4, OBS_DIM, PARAM_DIM)
    batched = ReplayBuffer(4, OBS_DIM, PARAM_DIM)
    rows = [transition(i) for i in range(6)]
    for row in rows:
        single.add(*row)
    batched.add(*(np.stack([np.asarray(row[f]) for row in rows]) for f in range(6)))
    for name in ReplayBuffer.FIELDS:
        np.testing.assert_array_equal(getattr(single, name), getattr(batched, name))
    assert (single.pointer, len(single)) == (batched.pointer, len(batched)) == (2, 4)


def test_sample_gives_tensors_of_stored_transitions():
    replay = ReplayBuffer(100, OBS_DIM, PARAM_DIM, seed=1)
    for i in range(10):
        replay.add(*transition(i))
    batch = replay.sample(64, device="cpu")
    assert batch.obs.shape == batch.next_obs.shape == (64, OBS_DIM)
    assert batch.x.shape == (64, PARAM_DIM)
    assert batch.k.shape == batch.reward.shape == batch.terminal.shape == (64,)
    assert batch.k.dtype == torch.int64 and batch.obs.dtype == torch.float32
    i = batch.reward.long()
    assert set(i.tolist()) <= set(range(10)) and len(set(i.tolist())) > 5  # only filled slots, spread
    torch.testing.assert_close(batch.obs[:, 0], i.float())
    torch.testing.assert_close(batch.next_obs[:, 0], -i.float())
    torch.testing.assert_close(batch.k, i % 4)
    torch.testing.assert_close(batch.terminal, (i % 2 == 0).float())


def test_state_dict_round_trip_restores_contents_and_sampling():
    replay = ReplayBuffer(8, OBS_DIM, PARAM_DIM, seed=2)
    for i in range(11):
        replay.add(*transition(i))
    replay.sample(5)
    state = replay.state_dict()
    restored = ReplayBuffer(8, OBS_DIM, PARAM_DIM, seed=99)
    restored.load_state_dict(state)
    assert (len(restored), restored.pointer) == (len(replay), replay.pointer)
    for a, b in zip(vars(replay.sample(32)).values(), vars(restored.sample(32)).values(), strict=True):
        torch.testing.assert_close(a, b)
    replay.add(*transition(20))
    restored.add(*transition(20))
    np.testing.assert_array_equal(replay.reward, restored.reward)


def test_bad_use_raises_clear_errors():
    with pytest.raises(ValueError, match="empty"):
        ReplayBuffer(4, OBS_DIM, PARAM_DIM).sample(2)
    with pytest.raises(ValueError, match="same sizes"):
        ReplayBuffer(4, OBS_DIM, PARAM_DIM).load_state_dict(ReplayBuffer(5, OBS_DIM, PARAM_DIM).state_dict())
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, OBS_DIM, PARAM_DIM)


def _resident_mb() -> float:
    with open("/proc/self/statm") as statm:
        return int(statm.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def test_a_large_buffer_costs_memory_only_as_it_fills():
    # 1e6 rows of 52 floats are 208 MB; whatever the allocator, none of it is resident before it is written.
    rows = 100_000  # 20.8 MB of rows
    obs, x = np.ones((rows, 21), np.float32), np.zeros((rows, 7), np.float32)
    zeros = np.zeros(rows, np.float32)
    before = _resident_mb()
    replay = ReplayBuffer(1_000_000, 21, 7)
    assert _resident_mb() - before < 10
    replay.add(obs, zeros, x, zeros, obs, zeros)
    assert 15 < _resident_mb() - before < 40
    assert replay.sample(4).obs.sum().item() == 4 * 21


def test_a_replay_state_in_the_earlier_one_array_per_field_form_still_loads():
    replay = ReplayBuffer(8, OBS_DIM, PARAM_DIM, seed=2)
    for i in range(5):
        replay.add(*transition(i))
    state = {key: value for key, value in replay.state_dict().items() if key != "rows"}
    state.update({name: getattr(replay, name)[: len(replay)].copy() for name in ReplayBuffer.FIELDS})
    state["k"] = state["k"].astype(np.int64)
    restored = ReplayBuffer(8, OBS_DIM, PARAM_DIM)
    restored.load_state_dict(state)
    np.testing.assert_array_equal(restored.rows, replay.rows)


SAVE_PEAK_SCRIPT = """
import resource, sys
from pathlib import Path
import numpy as np
from maple_rl.learner import ReplayBuffer
from maple_rl.training.checkpoint import load_checkpoint, save_checkpoint

def peak_mb():
    return resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024

rows = 200_000  # Stack's sizes: 63 MB of rows
replay = ReplayBuffer(1_000_000, 34, 8, seed=0)
rng = np.random.default_rng(0)
replay.add(rng.normal(size=(rows, 34)), rng.integers(0, 5, rows), rng.uniform(-1, 1, (rows, 8)),
           rng.normal(size=rows), rng.normal(size=(rows, 34)), np.zeros(rows))
state = {"epoch": 0, "agent": {}, "rng": {}, "counters": {}, "dims": (34, 5, 8)}
before = peak_mb()
save_checkpoint(Path(sys.argv[1]), {**state, "replay": replay.state_dict()})
grown = peak_mb() - before
restored = ReplayBuffer(1_000_000, 34, 8, seed=1)
restored.load_state_dict(load_checkpoint(sys.argv[1])["replay"])
assert (restored.rows[:rows] == replay.rows[:rows]).all()
assert restored.rng.integers(1 << 30) == replay.rng.integers(1 << 30)
print(grown)
"""


def test_a_checkpoint_of_the_replay_is_written_without_copies_of_it(tmp_path):
    # Pickled as numpy arrays, the rows went through copies of about nine times their size; an allocator
    # that keeps what it frees (tcmalloc) then grew by them at every checkpoint of a long run.
    out = subprocess.run(
        [sys.executable, "-c", SAVE_PEAK_SCRIPT, str(tmp_path / "latest.pt")],
        capture_output=True,
        text=True,
        check=True,
    )
    assert float(out.stdout) < 10  # MB of peak memory to save 63 MB of rows
