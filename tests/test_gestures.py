"""Gesture classifier on the real recordings, segmentation, gesture demonstrations and the CLI."""

import json
import os
from pathlib import Path

import numpy as np
import pytest

from maple_rl.cli.main import main
from maple_rl.prior import (
    GestureMapping,
    SequenceMapping,
    edit_distance,
    parse_sequence,
    sequence_from_gesture_file,
)
from maple_rl.prior.demonstration_file import load_demonstration, save_demonstration
from maple_rl.prior.gesture_classifier import GestureClassifier, train_gesture_classifier
from maple_rl.prior.gesture_data import GESTURE_NAMES, load_gesture_data
from maple_rl.prior.gesture_evaluation import classification_report
from maple_rl.prior.gesture_table import DEFAULT_GESTURE_TABLE, load_gesture_table
from maple_rl.prior.segmentation import segment_predictions
from maple_rl.prior.synthetic_demonstration import (
    DemoConfig,
    build_demonstration,
    demo_primitive_names,
    gestures_for_sequence,
    run_demo,
)
from maple_rl.sim.registry import reference_sequence

# The recordings are not part of the repository: beside it in shared/, or where MAPLE_RL_GESTURE_DATA says.
DATA = Path(
    os.environ.get(
        "MAPLE_RL_GESTURE_DATA", Path(__file__).resolve().parents[2] / "shared" / "data" / "gestures"
    )
)
TASK = ["atomic", "reach", "grasp", "push", "open"]

pytestmark = pytest.mark.skipif(
    not (DATA / "common_gestures.npz").is_file(), reason=f"no gesture data at {DATA}"
)


@pytest.fixture(scope="module")
def dataset():
    return load_gesture_data(DATA)


@pytest.fixture(scope="module")
def classifier(dataset):
    return train_gesture_classifier(dataset)  # about 2 s on one thread


@pytest.fixture(scope="module")
def model_file(classifier, tmp_path_factory):
    return classifier.save(tmp_path_factory.mktemp("model") / "gestures.pt")


def test_classifier_reaches_97_percent_on_the_test_split(dataset, classifier):
    report = classification_report(classifier, dataset.X_test, dataset.y_test)
    assert report["accuracy"] >= 0.97
    assert set(report["per_class"]) == set(GESTURE_NAMES)
    assert min(report["per_class"].values()) >= 0.9
    assert np.trace(np.array(report["confusion"])) == round(report["accuracy"] * len(dataset.y_test))


def test_saved_classifier_predicts_the_same(dataset, classifier, model_file):
    loaded = GestureClassifier.load(model_file)
    assert loaded.class_names == GESTURE_NAMES
    np.testing.assert_array_equal(loaded.predict(dataset.X_test), classifier.predict(dataset.X_test))


def test_segmentation_drops_flickers_and_merges_across_them():
    labels = list("aaaaa" + "b" + "aaaa" + "cc" + "bbbbbb" + "a" + "bbb" + "aaaa")
    segments = segment_predictions(labels, min_frames=3)
    assert [s.label for s in segments] == ["a", "b", "a"]
    assert (segments[0].start, segments[0].length) == (0, 10)  # the "b" flicker is absorbed
    assert (segments[1].start, segments[1].length) == (12, 10)
    assert segment_predictions(list("abab"), min_frames=2) == []
    with pytest.raises(ValueError, match="min_frames"):
        segment_predictions(labels, 0)


def test_gesture_mapping_recovers_sequences_under_ten_percent_noise(dataset, classifier):
    reference = ["grasp", "reach", "open", "push", "grasp", "reach", "open"]
    mapping = GestureMapping(classifier, TASK, min_frames=3)
    assert isinstance(mapping, SequenceMapping)
    assert gestures_for_sequence(reference, mapping.table, TASK)[:4] == ["grab", "point", "four", "two"]
    result = run_demo(reference, dataset, mapping, DemoConfig(frames_per_step=20, noise=0.1, episodes=30))
    assert result.summary["exact_recovery_rate"] >= 0.9
    assert result.summary["mean_edit_distance"] <= 0.2
    clean = run_demo(reference, dataset, mapping, DemoConfig(noise=0.0, episodes=5))
    assert clean.summary["exact_recovery_rate"] == 1.0


def test_noise_replaces_the_requested_fraction_with_other_gestures(dataset):
    rng = np.random.default_rng(0)
    frames, labels = build_demonstration(["grab", "point"], dataset, 50, 0.2, rng)
    assert frames.shape == (100, 57)
    truth = np.repeat([GESTURE_NAMES.index("grab"), GESTURE_NAMES.index("point")], 50)
    assert np.sum(labels != truth) == 20
    with pytest.raises(ValueError, match="noise"):
        build_demonstration(["grab"], dataset, 10, 1.5, rng)


def test_demonstration_file_round_trip_and_parse_sequence(dataset, model_file, tmp_path, monkeypatch):
    frames, _ = build_demonstration(["pinch", "point", "five"], dataset, 15, 0.0, np.random.default_rng(1))
    path = save_demonstration(
        tmp_path / "demo.npz", frames, min_frames=4, reference=["grasp", "reach", "open"]
    )
    loaded = load_demonstration(path)
    assert loaded.min_frames == 4 and loaded.reference == ("grasp", "reach", "open")
    seq = sequence_from_gesture_file(path, TASK, model_path=model_file)
    assert seq.names == ("grasp", "reach", "open") and seq.matrix.shape == (5, 3)
    np.save(tmp_path / "bare.npy", frames)
    monkeypatch.setattr("maple_rl.prior.gesture_classifier.DEFAULT_MODEL_PATH", model_file)
    assert parse_sequence(str(tmp_path / "bare.npy"), TASK).names == ("grasp", "reach", "open")
    with pytest.raises(ValueError, match="frames must be T x 57"):
        save_demonstration(tmp_path / "bad.npz", frames[:, :10])


def test_gesture_table_file_overrides_defaults(tmp_path):
    (tmp_path / "table.yaml").write_text("two: slide\nthumbsup: null\n")
    table = load_gesture_table(tmp_path / "table.yaml")
    assert (
        table["two"] == "slide"
        and table["thumbsup"] is None
        and table["grab"] == DEFAULT_GESTURE_TABLE["grab"]
    )
    (tmp_path / "bad.json").write_text(json.dumps({"wave": "push"}))
    with pytest.raises(ValueError, match="unknown gesture 'wave'.*thumbsup"):
        load_gesture_table(tmp_path / "bad.json")


def test_edit_distance():
    assert edit_distance(["grasp", "reach", "release"], ["grasp", "reach", "release"]) == 0
    assert edit_distance(["grasp", "release"], ["grasp", "reach", "release"]) == 1
    assert edit_distance(["push", "reach"], ["grasp", "reach", "release"]) == 2
    assert edit_distance([], ["grasp"]) == 1


def test_demo_primitive_names_keep_task_names_and_cover_all_primitives():
    names = demo_primitive_names(["grasp", "reach", "open"])
    assert names[:3] == ["grasp", "reach", "open"] and "release" not in names and "push" in names


def test_cli_eval_and_demo(model_file, tmp_path, capsys):
    assert (
        main(
            [
                "gestures",
                "eval",
                "--data",
                str(DATA),
                "--model",
                str(model_file),
                "--out",
                str(tmp_path),
                "--json",
            ]
        )
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    assert result["accuracy"] >= 0.97 and not result["trained"] and len(result["per_class"]) == 8
    assert (tmp_path / "gesture_confusion.png").stat().st_size > 1000
    demo = ["gestures", "demo", "--data", str(DATA), "--model", str(model_file), "--json"]
    assert (
        main([*demo, "--sequence", "grab, move, let go", "--noise", "0.1", "--save", str(tmp_path / "d.npz")])
        == 0
    )
    result = json.loads(capsys.readouterr().out)
    assert result["reference"] == ["grasp", "reach", "release"] and result["edit_distance"] == 0
    assert load_demonstration(tmp_path / "d.npz").reference == ("grasp", "reach", "release")
    assert main([*demo, "--sequence", "grasp, juggle"]) == 2
    assert "unknown primitive word 'juggle'" in capsys.readouterr().err


def test_cli_demo_task_uses_its_reference_sequence(model_file, capsys):
    demo = ["gestures", "demo", "--data", str(DATA), "--model", str(model_file), "--json"]
    assert main([*demo, "--task", "lift", "--episodes", "5"]) == 0
    result = json.loads(capsys.readouterr().out)
    assert result["reference"] == reference_sequence("lift") and result["exact_recovery_rate"] == 1.0
    assert main([*demo, "--task", "no_such_task"]) == 2
    assert "no_such_task" in capsys.readouterr().err
