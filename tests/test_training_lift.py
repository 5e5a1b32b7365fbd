"""The trainer on the real Lift task (robosuite/MuJoCo): train, checkpoint, resume, evaluate.

The resumed run must match an uninterrupted one row for row (wall-clock columns aside).
"""

import csv

import imageio.v2 as imageio
import numpy as np
import pytest

import maple_rl
from maple_rl.cli.main import main
from maple_rl.errors import UserError
from maple_rl.training import apply_overrides, evaluate_run, load_preset, train
from maple_rl.training.checkpoint import load_checkpoint
from maple_rl.training.evaluation import export_policy, record_video
from maple_rl.training.run_log import MACHINE_COLUMNS

# The smoke preset with budgets cut further: each epoch costs a few seconds of simulation.
LIFT_SMOKE = {"warmup_steps": "40", "expl_steps_per_epoch": "40", "eval_steps": "40", "eval_every": "1"}


def read_rows(run_dir):
    with (run_dir / "progress.csv").open() as f:
        return list(csv.DictReader(f))


def without_timing(rows):
    return [{k: v for k, v in row.items() if k not in MACHINE_COLUMNS} for row in rows]


def test_lift_smoke_run_checkpoints_resumes_and_evaluates(tmp_path):
    cfg = apply_overrides(load_preset("smoke"), {**LIFT_SMOKE, "epochs": "1"})
    run_dir = train(cfg, out=tmp_path / "resumed")
    (first_row,) = read_rows(run_dir)
    assert load_checkpoint(run_dir / "checkpoints" / "latest.pt")["epoch"] == 0

    assert train(apply_overrides(cfg, {"epochs": "2"}), resume=run_dir) == run_dir
    rows = read_rows(run_dir)
    assert [r["epoch"] for r in rows] == ["0", "1"] and rows[0] == first_row
    assert {"eval/stage/grasp", "eval/stage/lift", "expl/usage/grasp", "expl/usage/release"} <= set(rows[0])
    for row in rows:  # exploration's staged success: the share of its episodes that reached each stage
        episodes = int(row["expl/episodes"])
        reached = [float(row[f"expl/stage/{stage}"]) * episodes for stage in ("grasp", "lift")]
        assert reached == pytest.approx([round(count) for count in reached]) and min(reached) >= 0
    for row in rows:  # each primitive's mean affordance, whose call-weighted mean is the overall one
        used = {key.split("/")[-1]: int(value) for key, value in row.items() if key.startswith("expl/usage/")}
        scores = {name: float(row[f"expl/affordance/{name}"]) for name, count in used.items() if count}
        assert all(row[f"expl/affordance/{name}"] == "" for name, count in used.items() if not count)
        assert all(scores[name] == 1.0 for name in ("atomic", "release") if name in scores)
        weighted = sum(used[name] * score for name, score in scores.items()) / sum(used.values())
        assert float(row["expl/affordance_mean"]) == pytest.approx(weighted)
    # counters continue: one more 40-step episode, less the steps of a primitive the horizon cut (< 20)
    assert int(rows[1]["env_steps"]) > int(rows[0]["env_steps"]) + 20
    assert int(rows[1]["replay/size"]) > int(rows[0]["replay/size"])  # the replay was restored, then grew
    assert load_checkpoint(run_dir / "checkpoints" / "latest.pt")["epoch"] == 1
    uninterrupted = train(apply_overrides(cfg, {"epochs": "2"}), out=tmp_path / "uninterrupted")
    assert without_timing(read_rows(uninterrupted)) == without_timing(rows)

    result = evaluate_run(run_dir, episodes=2, seed=0)
    assert result["epoch"] == 1 and len(result["episodes"]) == 2
    assert all(episode["primitives"] for episode in result["episodes"])

    # The exported policy acts exactly as the run does, holds no replay, critics or optimizer, and
    # cannot be resumed as a run.
    policy = export_policy(run_dir, tmp_path / "policy")
    assert sum(p.stat().st_size for p in policy.rglob("*") if p.is_file()) < 5e6
    assert set(load_checkpoint(policy / "checkpoints" / "latest.pt")["agent"]) == {
        "dims", "epoch", "task_policy", "param_policy"
    }  # fmt: skip
    assert evaluate_run(policy, episodes=2, seed=0)["episodes"] == result["episodes"]
    with pytest.raises(UserError, match="exported policy"):
        train(cfg, resume=policy)

    video = record_video(policy, tmp_path / "rollout.mp4", episodes=1, image_size=96)
    steps = sum(len(e["primitives"]) for e in video["episodes"])
    assert video["frames"] >= steps >= 1  # one frame per control step, at least one per primitive
    frames = imageio.mimread(tmp_path / "rollout.mp4")
    assert len(frames) == video["frames"] and frames[0].shape == (96, 96, 3)


def test_a_traced_evaluation_shows_where_each_primitive_aimed_and_what_it_earned(smoke_lift_run, capsys):
    result = evaluate_run(smoke_lift_run, episodes=2, seed=0, trace=True)
    workspace = maple_rl.make("lift").unwrapped.task.workspace
    for episode in result["episodes"]:
        steps = episode["steps"]
        assert [step["primitive"] for step in steps] == episode["primitives"]
        assert sum(step["reward"] for step in steps) == pytest.approx(episode["return"])
        for stage, reached in episode["stage_success"].items():  # a stage is reached at some primitive
            assert reached == any(step["stage_success"][stage] for step in steps)
        for step in steps:
            if step["primitive"] in ("atomic", "release"):
                assert step["target"] is None and step["affordance"] == 1.0
            else:  # the mapped parameters lie in the primitive's bounds
                low, high = workspace.bounds(step["primitive"])
                assert np.all(low - 1e-9 <= step["target"]) and np.all(step["target"] <= high + 1e-9)
    assert evaluate_run(smoke_lift_run, episodes=2, seed=0)["episodes"] == [
        {key: value for key, value in episode.items() if key != "steps"} for episode in result["episodes"]
    ]  # tracing changes nothing else
    assert main(["eval", str(smoke_lift_run), "--episodes", "2", "--trace"]) == 0
    lines = capsys.readouterr().out.strip().splitlines()
    assert len(lines) == 2 + 2 + sum(len(e["steps"]) for e in result["episodes"])
    assert main(["eval", str(smoke_lift_run), "--trace", "--clutter", "low"]) == 2
    assert "leave out --video and --clutter" in capsys.readouterr().err
