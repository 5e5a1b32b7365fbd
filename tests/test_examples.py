"""The scripts in examples/ run end to end on the real simulator with tiny budgets."""

import runpy
import tempfile
from pathlib import Path

import imageio.v2 as imageio

import maple_rl

EXAMPLES = Path(__file__).resolve().parent.parent / "examples"


def example(name):
    """The example's `main(argv)`."""
    return runpy.run_path(str(EXAMPLES / name))["main"]


def test_stable_baselines3_sac_trains_and_saves_on_flat_lift(tmp_path, monkeypatch):
    monkeypatch.setattr(tempfile, "tempdir", str(tmp_path))  # SB3's quiet logger makes a folder there
    out = tmp_path / "sac_lift.zip"
    argv = [
        "--steps",
        "4",
        "--learning-starts",
        "2",
        "--batch-size",
        "2",
        "--horizon",
        "20",
        "--out",
        str(out),
    ]
    result = example("sb3_sac_lift.py")(argv)
    assert out.is_file() and result["primitives"] >= 1


def test_cleanrl_style_loop_stores_transitions_from_two_async_sub_envs():
    argv = [
        "--num-envs",
        "2",
        "--total-steps",
        "8",
        "--learning-starts",
        "4",
        "--batch-size",
        "4",
        "--hidden",
        "16",
    ]
    result = example("cleanrl_sac_vec.py")(argv)
    assert result["transitions"] == 8  # 4 vector steps of 2 sub-envs, no episode ends this early


def test_policy_video_example_plays_a_trained_run(tmp_path, smoke_lift_run):
    run = smoke_lift_run
    video = tmp_path / "policy.mp4"
    argv = [str(run), "--out", str(video), "--size", "64", "--max-primitives", "2"]
    assert example("record_policy_video.py")(argv)["episodes"] == 1
    frames = imageio.mimread(video)
    assert len(frames) > 2 and frames[0].shape == (64, 64, 3)  # the reset frame, then a frame per step


def test_primitive_aim_first_measures_the_target_the_affordance_score_judges(smoke_lift_run):
    argv = [str(smoke_lift_run), "--primitive", "grasp", "--first", "--episodes", "4", "--seed", "1000"]
    result = example("primitive_aim.py")(argv)
    assert result["episodes"] == 4 and len(result["offsets"]) == 4
    assert set(result["stages"]) == {"grasp", "lift"}
    # Lift scores a grasp 1 exactly when its target lies within 3 cm of the cube on every axis.
    for offset, score in zip(result["offsets"], result["affordance"], strict=True):
        assert (score == 1.0) == all(abs(value) <= 0.03 for value in offset), (offset, score)
    # Lift affords push nowhere: no keypoint to measure against, and a score of 0.
    push = example("primitive_aim.py")([*argv[:1], "--primitive", "push", "--first", "--episodes", "2"])
    assert push["offsets"] == [] and push["affordance"] == [0.0, 0.0]


def test_primitive_aim_measures_each_choice_in_the_episodes_maple_rl_eval_plays(smoke_lift_run):
    evaluation = maple_rl.evaluate_run(smoke_lift_run, episodes=3, seed=1000)["episodes"]
    thresholds = {"grasp": 0.03, "reach": 0.06, "push": None}  # Lift's per-axis ones; push: nowhere
    measured = 0
    for primitive, threshold in thresholds.items():
        argv = [str(smoke_lift_run), "--primitive", primitive, "--episodes", "3", "--seed", "1000"]
        result = example("primitive_aim.py")(argv)
        assert result["sequences"] == [episode["primitives"] for episode in evaluation]
        # Every choice of the primitive is scored; where Lift has a keypoint for it, its target is
        # measured, tagged with its episode's outcome and scored 1 exactly within the threshold.
        outcomes = [e["success"] for e in evaluation for name in e["primitives"] if name == primitive]
        assert len(result["affordance"]) == len(outcomes)
        measured += len(outcomes)
        if threshold is None:
            assert result["offsets"] == [] and set(result["affordance"]) <= {0.0}
            continue
        assert result["solved"] == outcomes and len(result["offsets"]) == len(outcomes)
        assert sum(result["first_in_episode"]) == sum(primitive in e["primitives"] for e in evaluation)
        for offset, score in zip(result["offsets"], result["affordance"], strict=True):
            assert (score == 1.0) == all(abs(value) <= threshold for value in offset), (offset, score)
    assert measured > 0  # the untrained policy chose at least one of them


def test_grasp_height_holds_the_cube_at_its_centre_and_misses_it_above_its_top():
    # Lift's cube has a 2 cm half-size: 3 cm above its centre the finger pads close above its top face.
    held = example("grasp_height.py")(["--task", "lift", "--heights", "0,3", "--episodes", "2"])
    assert held == {0.0: 1.0, 3.0: 0.0}
