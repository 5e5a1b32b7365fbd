"""The direct mapping f: Z -> O_p, o_p(t) and the overlap reward lambda_o (thesis 5.1.2, 5.2.1)."""

import json

import numpy as np
import pytest

from maple_rl.errors import UserError
from maple_rl.prior import DirectMapping, PriorKnowledge, SequenceMapping, parse_sequence

TASK = ["atomic", "reach", "grasp", "push", "open"]  # the original code's default order; "open" = release


def test_string_with_synonyms_maps_to_task_primitives_in_task_order():
    seq = parse_sequence("Pick -> move, let go", TASK)
    assert seq.names == ("grasp", "reach", "open")
    assert seq.matrix.shape == (5, 3) and seq.matrix.dtype == np.float32
    expected = np.zeros((5, 3), np.float32)
    expected[[2, 1, 4], [0, 1, 2]] = 1.0
    np.testing.assert_array_equal(seq.matrix, expected)


@pytest.mark.parametrize(
    ("description", "names"),
    [
        ("grasp reach release", ("grasp", "reach", "open")),
        (["GRAB", "carry", "drop"], ("grasp", "reach", "open")),
        ("shove; nudge, pick up", ("push", "atomic", "grasp")),
        ("take,go to,letgo", ("grasp", "reach", "open")),
    ],
)
def test_separators_and_synonyms(description, names):
    assert parse_sequence(description, TASK).names == names


def test_task_named_release_accepts_open_and_release():
    names = ["atomic", "reach", "grasp", "push", "release", "align"]
    seq = parse_sequence("grasp, orient, open, release", names)
    assert seq.names == ("grasp", "align", "release", "release")
    assert seq.matrix.shape == (6, 4)


def test_yaml_and_json_files(tmp_path):
    (tmp_path / "a.yaml").write_text("sequence: [grasp, reach, release]\n")
    (tmp_path / "b.json").write_text(json.dumps(["grasp", "reach"]))
    assert parse_sequence(str(tmp_path / "a.yaml"), TASK).names == ("grasp", "reach", "open")
    assert parse_sequence(tmp_path / "b.json", TASK).names == ("grasp", "reach")
    with pytest.raises(UserError, match="missing.yaml"):
        parse_sequence(str(tmp_path / "missing.yaml"), TASK)
    (tmp_path / "c.yaml").write_text("steps: [grasp]\n")
    with pytest.raises(UserError, match="sequence"):
        parse_sequence(tmp_path / "c.yaml", TASK)
    (tmp_path / "d.yaml").write_text("sequence: [grasp, reach\n")
    with pytest.raises(UserError, match=r"description file .*d\.yaml is not valid YAML: .*flow sequence"):
        parse_sequence(tmp_path / "d.yaml", TASK)
    (tmp_path / "e.json").write_text('["grasp",')
    with pytest.raises(UserError, match=r"e\.json is not valid JSON"):
        parse_sequence(tmp_path / "e.json", TASK)


def test_errors_name_the_word_and_list_accepted_words():
    with pytest.raises(ValueError, match=r"unknown primitive word 'juggle'.*accepted words:.*grab"):
        parse_sequence("grasp, juggle", TASK)
    with pytest.raises(ValueError, match=r"empty.*grasp"):
        parse_sequence(" , -> ", TASK)
    with pytest.raises(ValueError, match=r"'insert'.*'align'.*does not have"):
        parse_sequence("grasp, insert", TASK)
    # Wipe has no gripper primitives: words for them are rejected and not offered.
    with pytest.raises(ValueError, match="'grasp' primitive") as err:
        parse_sequence("grasp", ["atomic", "reach", "push"])
    assert "grab" not in str(err.value) and "shove" in str(err.value)


def test_direct_mapping_is_a_sequence_mapping():
    mapping = DirectMapping(TASK)
    assert isinstance(mapping, SequenceMapping)
    assert mapping("grasp").names == ("grasp",)


def test_vector_is_column_t_then_zero_past_the_end():
    prior = PriorKnowledge(parse_sequence("grasp, reach", TASK).matrix)
    np.testing.assert_array_equal(prior.vector(0), [0, 0, 1, 0, 0])
    np.testing.assert_array_equal(prior.vector(1), [0, 1, 0, 0, 0])
    for t in (2, 3, 100):
        assert prior.vector(t).dtype == np.float32
        np.testing.assert_array_equal(prior.vector(t), np.zeros(5))


def test_shaping_is_alpha_for_agreement_zero_for_orthogonal_and_past_the_end():
    prior = PriorKnowledge(parse_sequence("grasp, reach", TASK).matrix, alpha_o=4.0)
    assert prior.shaping(np.array([0, 0, 1, 0, 0.0]), 0) == pytest.approx(4.0)
    assert prior.shaping(np.array([0.5, 0, 0, 0.5, 0]), 0) == 0.0
    probs = np.array([0.1, 0.2, 0.4, 0.2, 0.1])
    assert prior.shaping(probs, 0) == pytest.approx(4.0 * 0.4 / np.linalg.norm(probs))
    assert prior.shaping(probs, 2) == 0.0
    with pytest.raises(ValueError, match="shape"):
        prior.shaping(np.ones(3), 0)
