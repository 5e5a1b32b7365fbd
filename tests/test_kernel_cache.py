"""A configuration's first run compiles its numba kernels in a child process and only loads them itself."""

import os
import subprocess
import sys

from maple_rl.training import load_preset
from maple_rl.training.kernel_cache import CHILD_FLAG, stamp_path


def test_first_run_fills_the_kernel_cache_in_a_child_and_compiles_nothing_itself(tmp_path, monkeypatch):
    env = {**os.environ, "MAPLE_RL_CACHE": str(tmp_path / "cache"), "OMP_NUM_THREADS": "1"}
    for inherited in (CHILD_FLAG, "NUMBA_CACHE_DIR"):  # set by this process's robosuite import
        env.pop(inherited, None)
    command = [sys.executable, "-m", "maple_rl.cli.main", "train", "--task", "lift", "--preset", "smoke"]
    command += ["--epochs", "1", "--out", str(tmp_path / "runs")]
    subprocess.run(command, env=env, capture_output=True, check=True)

    monkeypatch.setenv("MAPLE_RL_CACHE", env["MAPLE_RL_CACHE"])
    monkeypatch.delenv("NUMBA_CACHE_DIR", raising=False)
    cfg = load_preset("smoke")  # the run's configuration: task lift, precision auto, device auto
    stamp = stamp_path(cfg)
    assert stamp.exists()
    kernels = [path for path in (tmp_path / "cache" / "numba").rglob("*.nbi")]
    names = " ".join(path.name for path in kernels)
    for kernel in ("osc_kernel", "relu", "policy_objective"):  # the fast path's and the learner's
        assert kernel in names, names
    # Written by the child before the stamp; the run itself, after the stamp, wrote no kernel.
    assert all(path.stat().st_mtime_ns <= stamp.stat().st_mtime_ns for path in kernels)
    assert not [
        p for p in (tmp_path / "cache").rglob("*.nbc") if p.stat().st_mtime_ns > stamp.stat().st_mtime_ns
    ]
