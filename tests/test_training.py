"""Training configs, presets and overrides; the run directory; exact resume; checkpoints; evaluation; CLI."""

import csv
import dataclasses
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest

import maple_rl
from maple_rl.cli.main import LIBRARY_DIRS, TCMALLOC, main
from maple_rl.learner import HybridSAC
from maple_rl.training import apply_overrides, evaluate_run, load_agent, load_preset, train
from maple_rl.training.checkpoint import load_checkpoint
from maple_rl.training.collector import Collector, build_prior
from maple_rl.training.config import PriorConfig, config_from_dict
from maple_rl.training.interrupts import deferred_interrupts
from maple_rl.training.run_log import MACHINE_COLUMNS, RENAMED_COLUMNS, TRAIN_COLUMNS, RunLog


def toy_smoke(**overrides):
    """The smoke preset on toy_point: a few seconds of training."""
    base = {"env.task": "toy_point", "epochs": "3", "env.affordance_penalty": "2"}
    return apply_overrides(load_preset("smoke"), {**base, **overrides})


def read_rows(run_dir):
    with (run_dir / "progress.csv").open() as f:
        return list(csv.DictReader(f))


def test_presets_follow_the_original_code_and_the_thesis_tables():
    maple, thesis, prior = load_preset("maple"), load_preset("thesis"), load_preset("thesis_prior")
    assert (maple.sac.gamma, maple.budget_unit, maple.env.horizon_unit) == (0.99, "steps", "steps")
    assert (maple.warmup_steps, maple.expl_steps_per_epoch, maple.updates_per_epoch) == (30_000, 3_000, 1_000)
    assert (maple.eval_every, maple.eval_steps, maple.sac.batch_size, maple.replay_size) == (
        10,
        3_000,
        1024,
        10**6,
    )
    assert (maple.env.reward_scale, maple.env.affordance_penalty, maple.env.horizon) == (5.0, 15.0, 150)
    assert (thesis.sac.gamma, thesis.budget_unit, thesis.env.horizon_unit) == (
        0.95,
        "primitives",
        "primitives",
    )
    assert (thesis.warmup_steps, thesis.expl_steps_per_epoch, thesis.env.horizon) == (30_000, 3_000, 150)
    assert (thesis.env.affordance_penalty, thesis.sac.task_entropy_final, thesis.sac.param_entropy_final) == (
        3.0,
        0.5,
        -1.0,
    )
    assert (prior.warmup_steps, prior.env.horizon, prior.env.affordance_penalty) == (20_000, 100, 0.0)
    assert (prior.prior.alpha_o, prior.sac.entropy_switch_epoch) == (4.0, -1)
    assert load_preset("smoke").sac.batch_size == 64


def test_overrides_are_parsed_to_the_field_types():
    cfg = apply_overrides(
        load_preset("maple"),
        {
            "sac.gamma": "0.95",
            "replay_size": "1e5",
            "save_replay": "false",
            "env.primitives": "reach, grasp",
            "prior.sequence": "grasp, reach",
            "env.task": "stack",
        },
    )
    assert cfg.sac.gamma == 0.95 and cfg.replay_size == 100_000 and cfg.save_replay is False
    assert cfg.env.primitives == ("reach", "grasp") and cfg.prior.sequence == "grasp, reach"
    assert cfg.env.task == "stack" and load_preset("maple").sac.gamma == 0.99  # presets stay untouched
    assert apply_overrides(cfg, {"prior.sequence": "none"}).prior.sequence is None


def test_bad_fields_values_and_presets_raise_listing_the_valid_ones():
    with pytest.raises(ValueError, match=r"unknown config field 'sac.gama'.*sac\.gamma"):
        apply_overrides(load_preset("maple"), {"sac.gama": "0.9"})
    with pytest.raises(ValueError, match="valid presets: maple, thesis, thesis_prior, smoke"):
        load_preset("fast")
    with pytest.raises(ValueError, match="seed must be int"):
        apply_overrides(load_preset("maple"), {"seed": "1.5"})
    with pytest.raises(ValueError, match="budget_unit must be one of steps, primitives"):
        apply_overrides(load_preset("maple"), {"budget_unit": "episodes"})


def test_config_json_of_older_versions_still_loads():
    # async_collection is pipelined_collection now; sac.num_threads is gone (torch_threads always set a
    # run's threads). An old config.json, and an old sweep's overrides, still load.
    saved = dataclasses.asdict(load_preset("smoke"))
    del saved["pipelined_collection"]
    saved["async_collection"] = True
    saved["sac"]["num_threads"] = 1
    del saved["sac"]["kernels"]
    expected = apply_overrides(load_preset("smoke"), {"pipelined_collection": "true"})
    assert config_from_dict(saved) == expected
    assert saved["sac"]["num_threads"] == 1 and "pipelined_collection" not in saved  # the caller's data
    assert apply_overrides(load_preset("smoke"), {"async_collection": "true"}) == expected


def test_a_resumed_run_of_an_older_version_writes_todays_column_names(tmp_path):
    # progress.csv of a run from before the task/param names: resuming it rewrites the header.
    old_names = {new: old for old, new in RENAMED_COLUMNS.items()}
    header = ["epoch", *(old_names.get(column, column) for column in TRAIN_COLUMNS)]
    with (tmp_path / "progress.csv").open("w", newline="") as f:
        csv.writer(f).writerows(
            [header, ["0", *["1.0"] * len(TRAIN_COLUMNS)], ["1", *["2.0"] * len(TRAIN_COLUMNS)]]
        )
    log = RunLog(tmp_path, ["reach"], resume_after_epoch=0)
    log.write_row({"epoch": 1, "train/alpha_task": 3.0}, [])
    log.close()
    rows = read_rows(tmp_path)
    assert list(rows[0]) == ["epoch", *TRAIN_COLUMNS]
    assert [row["train/alpha_task"] for row in rows] == ["1.0", "3.0"]


def test_run_directory_has_the_documented_format(tmp_path):
    run_dir = train(toy_smoke(seed="4"), out=tmp_path)
    assert run_dir.name.startswith("toy_point_smoke_s4_")
    config = json.loads((run_dir / "config.json").read_text())
    assert config["sac"]["batch_size"] == 64 and "maple_rl_version" in config
    rows = read_rows(run_dir)
    assert [int(r["epoch"]) for r in rows] == [0, 1, 2]
    header = list(rows[0])
    assert header[:7] == [
        "epoch",
        "env_steps",
        "primitives",
        "wall_time_s",
        "eval/success_rate",
        "eval/return",
        "eval/episodes",
    ]
    assert {"eval/stage/reach", "expl/usage/move", "expl/usage/press", "train/q1_loss", "replay/size"} <= set(
        header
    )
    # Budgets: 80 warm-up + 80 per epoch low-level steps in whole episodes of at most 40 (a cut
    # primitive's steps left out); a collection stops once less than an episode is left: 41-80 steps.
    steps = [int(r["env_steps"]) for r in rows]
    assert 2 * 40 < steps[0] <= 2 * 80
    assert all(40 < later - earlier <= 80 for earlier, later in zip(steps[:-1], steps[1:], strict=True))
    used = sum(int(rows[-1][f"expl/usage/{name}"]) for name in ("move", "press"))
    assert int(rows[-1]["primitives"]) - int(rows[-2]["primitives"]) == used
    assert rows[0]["prior/shaping_mean"] == ""  # no prior configured
    evaluation = json.loads((run_dir / "eval" / "epoch_00002.json").read_text())
    assert evaluation["epoch"] == 2 and len(evaluation["episodes"]) == int(rows[2]["eval/episodes"])
    assert set(evaluation["episodes"][0]) == {"primitives", "success", "solved_at", "return", "stage_success"}
    for episode in evaluation["episodes"]:  # solved_at: the primitive count at the first success
        solved_at = episode["solved_at"]
        assert (solved_at is not None) == episode["success"]
        assert solved_at is None or 1 <= solved_at <= len(episode["primitives"])
    assert {p.name for p in (run_dir / "checkpoints").iterdir()} == {
        "latest.pt",
        "epoch_00000.pt",
        "epoch_00001.pt",
        "epoch_00002.pt",
    }
    assert any((run_dir / "tb").iterdir())


def test_interrupted_and_resumed_run_equals_an_uninterrupted_one(tmp_path, monkeypatch):
    # A replay of 60 transitions wraps during the run, so the roll-back of overwritten rows is exercised.
    cfg = toy_smoke(epochs="4", replay_size="60", checkpoint_every="3", seed="1")
    straight = train(cfg, out=tmp_path / "straight")

    real_update, calls = HybridSAC.update, []

    def interrupted_update(self, batch):
        calls.append(1)
        if len(calls) == 25:  # halfway through epoch 2's 10 updates
            raise KeyboardInterrupt
        return real_update(self, batch)

    monkeypatch.setattr(HybridSAC, "update", interrupted_update)
    with pytest.raises(KeyboardInterrupt):
        train(cfg, out=tmp_path / "interrupted")
    monkeypatch.setattr(HybridSAC, "update", real_update)
    (interrupted,) = (tmp_path / "interrupted").iterdir()
    assert load_checkpoint(interrupted / "checkpoints" / "latest.pt")["epoch"] == 1
    assert len(read_rows(interrupted)) == 2  # epochs 0 and 1; epoch 2 was cut short
    train(resume=interrupted)

    def comparable(rows):
        return [{k: v for k, v in row.items() if k not in MACHINE_COLUMNS} for row in rows]

    assert comparable(read_rows(interrupted)) == comparable(read_rows(straight))
    assert len(read_rows(straight)) == 4


def test_resume_refuses_a_changed_config_and_corrupt_checkpoints(tmp_path):
    run_dir = train(toy_smoke(epochs="1"), out=tmp_path)
    with pytest.raises(ValueError, match="sac.gamma"):
        train(apply_overrides(toy_smoke(epochs="2"), {"sac.gamma": "0.5"}), resume=run_dir)
    (run_dir / "checkpoints" / "latest.pt").write_bytes(b"not a checkpoint")
    with pytest.raises(ValueError, match="is corrupt or not a maple-rl checkpoint"):
        train(resume=run_dir)


def test_evaluate_run_and_load_agent_reload_the_trained_policy(tmp_path):
    run_dir = train(toy_smoke(epochs="1"), out=tmp_path)
    agent = load_agent(run_dir)
    assert (agent.obs_dim, agent.num_primitives, agent.param_dim) == (5, 2, 2)
    result = evaluate_run(run_dir, episodes=4, seed=3)
    assert result["num_episodes"] == len(result["episodes"]) == 4 and result["epoch"] == 0
    assert 0.0 <= result["success_rate"] <= 1.0
    assert result["mean_return"] == pytest.approx(np.mean([e["return"] for e in result["episodes"]]))
    assert evaluate_run(run_dir, episodes=4, seed=3)["episodes"] == result["episodes"]  # deterministic
    with pytest.raises(ValueError, match="clutter"):
        evaluate_run(run_dir, episodes=1, env_overrides={"clutter": "high"})


class FixedAgent:
    """Always picks `move` to the origin with task-policy probabilities (0.8, 0.2)."""

    def act(self, obs, deterministic=False):
        self.last_obs = obs
        return 0, np.zeros(2, np.float32), np.array([0.8, 0.2], np.float32)


class ListReplay:
    def __init__(self):
        self.rows = []

    def add(self, *row):
        self.rows.append(row)


def test_prior_knowledge_augments_observations_and_shapes_rewards():
    env = maple_rl.make("toy_point", horizon=3)
    prior_cfg = PriorConfig(sequence="press, move", alpha_o=4.0, shaping_on="policy")
    prior = build_prior(prior_cfg, env.primitive_names)
    replay = ListReplay()
    collector = Collector(env, FixedAgent(), np.random.default_rng(0), prior, prior_cfg)
    (episode,) = collector.collect(3, "primitives", deterministic=False, replay=replay)
    obs, k, x, reward, next_obs, terminal = replay.rows[0]
    assert obs.shape == (7,) and np.array_equal(obs[5:], [0, 1]) and np.array_equal(next_obs[5:], [1, 0])
    assert np.array_equal(replay.rows[2][0][5:], [0, 0])  # past the sequence's end
    cos = np.array([0.8, 0.2]) / np.linalg.norm([0.8, 0.2])
    assert episode.shaping == pytest.approx([4.0 * cos[1], 4.0 * cos[0], 0.0], rel=1e-6)
    assert [row[3] for row in replay.rows] == pytest.approx(
        list(np.add(_env_rewards(prior_cfg), episode.shaping)), rel=1e-5
    )


def _env_rewards(prior_cfg):
    # The same episode without the prior: the env's rewards alone.
    env = maple_rl.make("toy_point", horizon=3)
    replay = ListReplay()
    Collector(env, FixedAgent(), np.random.default_rng(0)).collect(3, "primitives", False, replay)
    return [row[3] for row in replay.rows]


def test_training_with_a_prior_logs_shaping_and_widens_the_observation(tmp_path):
    run_dir = train(toy_smoke(epochs="1", **{"prior.sequence": "move, press"}), out=tmp_path)
    assert float(read_rows(run_dir)[0]["prior/shaping_mean"]) > 0.0
    assert load_agent(run_dir).obs_dim == 5 + 2


def test_cli_train_and_eval(tmp_path, capsys):
    status = main(
        ["train", "--task", "toy_point", "--preset", "smoke", "--epochs", "1", "--out", str(tmp_path)]
        + ["--sac.gamma", "0.9", "--set", "env.affordance_penalty=2", "--env.horizon=30"]
    )
    assert status == 0
    (run_dir,) = tmp_path.iterdir()
    config = json.loads((run_dir / "config.json").read_text())
    assert (config["sac"]["gamma"], config["env"]["affordance_penalty"], config["env"]["horizon"]) == (
        0.9,
        2.0,
        30,
    )
    capsys.readouterr()
    assert main(["eval", str(run_dir), "--episodes", "3"]) == 0
    out = capsys.readouterr().out
    assert "success rate" in out and "mean return" in out and len(out.strip().splitlines()) == 5
    assert main(["train", "--task", "toy_point", "--preset", "smoke", "--sac.gama", "0.9"]) == 2
    err = capsys.readouterr().err
    assert (
        "unknown config field 'sac.gama'" in err and "sac.gamma" in err and len(err.strip().splitlines()) == 1
    )


def test_a_ctrl_c_during_an_epochs_commit_arrives_after_it():
    # Between an epoch's progress row and its checkpoint a Ctrl-C would leave the log an epoch ahead.
    # A suite started from a script in the background ignores SIGINT; a terminal's Ctrl-C raises.
    outer, steps = signal.signal(signal.SIGINT, signal.default_int_handler), []
    try:
        with pytest.raises(KeyboardInterrupt), deferred_interrupts():
            os.kill(os.getpid(), signal.SIGINT)
            time.sleep(0.05)  # Python runs signal handlers between bytecodes: this one must only record
            steps.append("row and checkpoint written")
        assert steps == ["row and checkpoint written"]
        assert signal.getsignal(signal.SIGINT) is signal.default_int_handler
    finally:
        signal.signal(signal.SIGINT, outer)


@pytest.mark.parametrize("stop", [signal.SIGINT, signal.SIGTERM])  # Ctrl-C, a cluster scheduler's stop
def test_ctrl_c_in_the_cli_saves_the_last_epoch_and_exits_cleanly(tmp_path, stop):
    command = [sys.executable, "-m", "maple_rl.cli.main", "train", "--task", "toy_point", "--preset", "smoke"]
    process = subprocess.Popen(
        [*command, "--epochs", "100000", "--out", str(tmp_path)],
        stderr=subprocess.PIPE,
        text=True,
        # A shell that starts the suite in the background ignores SIGINT for its children; a user's
        # terminal does not. Give the child the terminal's default, as a Ctrl-C would find it.
        preexec_fn=lambda: signal.signal(signal.SIGINT, signal.SIG_DFL),
    )
    deadline = time.monotonic() + 300  # start-up (imports, numba's first compile) is slow on a loaded machine
    while not list(tmp_path.glob("*/checkpoints/epoch_00000.pt")) and time.monotonic() < deadline:
        assert process.poll() is None, process.communicate()[1]
        time.sleep(0.2)
    assert list(tmp_path.glob("*/checkpoints/epoch_00000.pt")), "no epoch finished within 300 s"
    process.send_signal(stop)
    _, err = process.communicate(timeout=180)  # generous: a loaded 2-core machine is slow to exit
    assert process.returncode == 130 and "Traceback" not in err and "--resume" in err, err[-3000:]
    (run_dir,) = tmp_path.iterdir()
    saved = load_checkpoint(run_dir / "checkpoints" / "latest.pt")["epoch"]
    assert saved >= 0 and len(read_rows(run_dir)) == saved + 1


@pytest.mark.skipif(
    not any(os.path.exists(os.path.join(d, TCMALLOC)) for d in LIBRARY_DIRS), reason="tcmalloc not installed"
)
def test_the_command_line_runs_with_tcmalloc_unless_told_not_to():
    code = (
        "from maple_rl.cli.main import preload_tcmalloc; preload_tcmalloc(); "
        "from maple_rl.learner.cpu.allocator import loaded_allocator; print(loaded_allocator())"
    )
    for opt_out, expected in (("1", "tcmalloc"), ("0", "system")):
        env = {key: value for key, value in os.environ.items() if key != "LD_PRELOAD"}
        env["MAPLE_RL_TCMALLOC"] = opt_out
        done = subprocess.run(
            [sys.executable, "-c", code], env=env, capture_output=True, text=True, check=True
        )
        assert done.stdout.strip() == expected, done.stderr
